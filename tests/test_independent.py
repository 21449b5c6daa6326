"""Independent checks of the headline numbers: Tables I and III against references that share no code with the engine.

The tests of ``test_experiments.py`` pin Tables I and III to files that payloadctl itself wrote (``tests/data``):
they notice a change, not an error that was there from the start. The checks here recompute what they can from
the paper alone (Beyhan et al., "Adaptive Fuzzy and Sliding-Mode Control of a Robot Manipulator with Varying
Payload", IEEE CDC 2011), with every constant typed in from the paper and the project's reading of it:

- the SMC's end error of Table I from the boundary-layer closed form (eqs. 18, 22-23, 27 at rest);
- the AFC's trajectories of Sections V-A and V-B over their first 10 s from a plain-Python transcription of
  eqs. (2), (6)-(7), (12)-(14) and (28), with the sampled-data conventions of the loop (zero-order hold at 1 ms,
  one classical RK4 step per sample, the critically damped prefilter, forward-Euler adaptation).

payloadctl is imported only to obtain the engine's result under test (``registry.scenario`` and the scenario's
``simulate``); the references use ``math`` and ``numpy`` and nothing of payloadctl's plants, controllers,
fuzzy basis or simulation.
"""

from __future__ import annotations

import bisect
import csv
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from payloadctl import registry

DATA = Path(__file__).parent / "data"
PI = math.pi

# ------------------------------------------------------------------------------------ the paper's constants
GRAVITY = 9.81  # g, m/s^2 (Section II, Table II)
ARM = dict(K=568.0, L=0.4, r=0.075)  # Delft arm, eq. (2): spring constant N/m, link length m, spring arm m
ARM_INPUT = (0.02, 0.20)  # u in [2, 20] cm (Section II), in metres
SERVO = dict(K=0.0536, b=3e-6, R=9.5, J=1.91e-4, L=0.042, m=0.03)  # DC servo, eq. (28) and Table II
SERVO_INPUT = (-10.0, 10.0)  # amplifier limit, V (the paper gives none: the project's assumption)
F0, G0 = 24.52, -226.59  # nominal f0, g0 of the arm at x1 = pi/2, m0 = 1.175 kg (Section V)

# the SMC of Section V-A: surface slope lambda (1/s), switching gain k (m, input units), boundary layer phi
SMC_LAMBDA, SMC_GAIN, SMC_PHI = 10.0, 10.0, 10.0
VA_PAYLOADS = (0.35, 1.6, 0.35, 0.9, 0.35, 1.2, 0.35, 0.7, 0.35, 1.8)  # kg, every 10 s
VA_SETPOINTS = (2 * PI / 3, PI / 3, 5 * PI / 6, PI / 2)  # rad, every 25 s
VB_SETPOINTS = (PI / 2, PI / 4, 3 * PI / 4, PI / 3, 2 * PI / 3)  # rad, every 20 s

SAMPLE_TIME = 1e-3  # s, controller period (zero-order hold)
PREFILTER_OMEGA = 2.0  # omega_n of the critically damped reference prefilter, rad/s
CHECK_DURATION = 10.0  # s of the AFC trajectories compared


@pytest.fixture(scope="module")
def va():
    return registry.scenario("paper_va")


# ------------------------------------------------------------------------ 1. the SMC's end error, closed form
def holding_input(m: float) -> float:
    """u_hold = m g L / (K r), m: the input at which eq. (2) is at rest, x2' = sin x1 (g/L - K r u / (L^2 m)) = 0,
    whatever the angle."""
    return m * GRAVITY * ARM["L"] / (ARM["K"] * ARM["r"])


def smc_rest_error(m: float) -> float:
    """Signed error e = x_d - x1 (rad) at which the paper's SMC holds payload ``m`` at rest in its boundary layer."""
    u_eq = F0 / abs(G0)  # eq. (22) at rest (x_d'' = 0, e' = 0), for g0 < 0
    return (u_eq - holding_input(m)) * SMC_PHI / (SMC_GAIN * SMC_LAMBDA)


def test_table_i_smc_end_error_is_the_boundary_layer_closed_form(va):
    """|e|end of the SMC (Table I) = |u_hold(1.8) - u_eq| phi / (k lambda), the rest point of the boundary layer.

    Derivation. With e = x_d - x1 and sigma = e' + lambda e (eq. 18, n = 2), the law of eqs. (22)-(23) with
    sat (eq. 27) in place of sgn, written for g0 < 0 in input units (k in metres), is

        u = (-f0 + x_d'' + lambda e') / g0 - k sat(sigma / phi)
          = u_eq - k sat(sigma / phi),   u_eq = f0 / |g0| at rest (x_d'' = 0, e' = 0).

    The last payload, 1.8 kg, acts from 90 s and the last set-point, pi/2, from 75 s; over the last second
    (99 to 100 s) the prefilter's residual is below 1e-18 rad and the closed loop, whose linearisation
    e'' + (|g| k / phi) e' + (|g| k / phi) lambda e = const has poles near -10.8 and -137 1/s, has settled to
    its rest point: x2 = 0 and x2' = 0. At rest eq. (2) reads sin x1 (g/L - K r u / (L^2 m)) = 0, so the applied
    input is u_hold(m) = m g L / (K r) at any angle (0.1658 m for 1.8 kg, inside the limits [0.02, 0.20] m, so
    unsaturated). In the linear zone (|sigma| < phi) with e' = 0, sigma = lambda e and

        u_eq - k lambda e / phi = u_hold   =>   e = (u_eq - u_hold) phi / (k lambda),

    here (0.10821 - 0.16580) * 10 / (10 * 10) = -5.759e-3 rad (x1 above the set-point; sigma / phi = -5.8e-3,
    well inside the layer). The output disturbance acts on [53, 53.1) s only, so the measured and the plant's
    own error agree over the last second, and |e|end, the mean |e| over it, is |e| of the rest point.

    Tolerance. The closed form is exact for the sampled loop too (at rest the held input does not change), so
    what is left is floating-point rounding of the discrete rest point: e is the difference of two numbers near
    pi/2 (ulp 2.2e-16 rad) and the loop settles within some tens of ulps of the exact fixed point, measured
    1.5e-14 rad absolute, 2.6e-12 relative. rtol = 1e-9 leaves a factor of about 400 over that and still catches
    anything that moves the rest point: the paper's f0 read as 24.525 in place of 24.52 moves it by 4e-4, a
    boundary layer of 10.0001 in place of 10 by 1e-5 (relative).
    """
    want = smc_rest_error(VA_PAYLOADS[-1])
    assert want == pytest.approx(-5.759e-3, rel=1e-3)  # the hand value above
    result = va.simulate("smc")
    assert result.ok
    np.testing.assert_allclose(result.metrics.end_error, abs(want), rtol=1e-9, atol=0)
    np.testing.assert_allclose(result.metrics.end_error_state, abs(want), rtol=1e-9, atol=0)
    last = result.t >= 99.0 - 1e-9
    np.testing.assert_allclose(result.e[last], want, rtol=1e-9, atol=0)  # signed: x1 above the set-point
    assert np.all(np.abs(result.x[last, 1]) < 1e-12)  # at rest
    # the committed Table I (tests/data/table1.csv, written by `payloadctl reproduce`) holds the same number
    rows = {(r["controller"], r["source"]): r for r in csv.DictReader((DATA / "table1.csv").read_text().splitlines())}
    np.testing.assert_allclose(float(rows["smc", "payloadctl"]["end_error"]), abs(want), rtol=1e-9, atol=0)


# ------------------------------------------------------------------ 2. the AFC, transcribed from the paper
@dataclasses.dataclass(frozen=True)
class AfcCase:
    """One AFC run written out from the paper: plant, controller constants and signals (SI units)."""

    scenario: str
    accel: object  # (x1, x2, u, m) -> x2', eq. (2) or (28)
    u_limits: tuple
    x0: tuple
    payload: tuple  # (switching times s, values kg)
    setpoint: tuple  # (switching times s, values rad)
    disturbance: tuple  # output disturbance (times s, values rad), added to the measured x1
    feedback: tuple  # (lambda_1, lambda_2) of e'' + lambda_1 e' + lambda_2 e = 0 (eq. 5)
    p_n: tuple  # last column of P (eq. 12)
    gamma_f: float
    gamma_g: float
    w_g0: float  # w_g(0) for every rule (w_f(0) = 0)
    gain_sign: float  # sign of g(x): the projection keeps gain_sign * w_g,i >= gain_bound
    gain_bound: float


def arm_accel(x1, x2, u, m):
    """Eq. (2): x2' = sin(x1) g / L - sin(x1) K r u / (L^2 m)."""
    K, L, r = ARM["K"], ARM["L"], ARM["r"]
    return math.sin(x1) * GRAVITY / L - math.sin(x1) * K * r * u / (L * L * m)


def servo_accel(x1, x2, u, m):
    """Eq. (28): x2' = -(K^2 + b R) / (R J) x2 - m_L g L / J sin(x1) + K / (R J) u."""
    K, b, R, J, L = SERVO["K"], SERVO["b"], SERVO["R"], SERVO["J"], SERVO["L"]
    return -(K * K + b * R) / (R * J) * x2 - m * GRAVITY * L / J * math.sin(x1) + K / (R * J) * u


VA_AFC = AfcCase(
    scenario="paper_va",
    accel=arm_accel,
    u_limits=ARM_INPUT,
    x0=(PI / 2, 0.0),
    payload=(tuple(10.0 * j for j in range(10)), VA_PAYLOADS),
    setpoint=(tuple(25.0 * j for j in range(4)), VA_SETPOINTS),
    disturbance=((0.0, 53.0, 53.1), (0.0, 0.2, 0.0)),  # +0.2 rad on [53, 53.1) s
    feedback=(20.0, 100.0),
    p_n=(10.0, 1.0),
    gamma_f=10.0,
    gamma_g=500.0,
    w_g0=G0,
    gain_sign=-1.0,
    gain_bound=10.0,
)

VB_AFC = AfcCase(
    scenario="paper_vb",
    accel=servo_accel,
    u_limits=SERVO_INPUT,
    x0=(0.0, 0.0),
    payload=((0.0,), (SERVO["m"],)),
    setpoint=(tuple(20.0 * j for j in range(5)), VB_SETPOINTS),
    disturbance=((0.0,), (0.0,)),
    feedback=(50.0, 15.0),  # the paper's literal "lambda_1 = 50, lambda_2 = 15"
    p_n=(10.0, 1.0),
    gamma_f=100.0,
    gamma_g=500.0,
    w_g0=20.0,
    gain_sign=1.0,
    gain_bound=1.0,
)

CENTRES = np.array([j * PI / 10 for j in range(11)])  # Section V: 0, pi/10, ..., pi rad
WIDTH = PI / 10  # standard deviation sigma, rad


def piecewise(times, values, t):
    """values[j] for times[j] <= t < times[j+1] (a switch at a sample instant acts from that sample on)."""
    return values[bisect.bisect_right(times, t + 1e-9 * SAMPLE_TIME) - 1]


def basis(x1):
    """Normalised Gaussian basis (Wang's fuzzy basis functions): phi_i = mu_i / sum_j mu_j,
    mu_i = exp(-((x1 - c_i) / sigma)^2 / 2)."""
    mu = np.array([math.exp(-0.5 * ((x1 - c) / WIDTH) ** 2) for c in CENTRES])
    return mu / mu.sum()


def rk4_step(accel, x, u, m, h):
    """One classical RK4 step of x1' = x2, x2' = accel(x1, x2, u, m) of size h (s), u and m held."""

    def f(s):
        return np.array([s[1], accel(s[0], s[1], u, m)])

    x = np.asarray(x, dtype=float)
    k1 = f(x)
    k2 = f(x + 0.5 * h * k1)
    k3 = f(x + 0.5 * h * k2)
    k4 = f(x + h * k3)
    x1, x2 = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return float(x1), float(x2)


def afc_reference(case: AfcCase, duration: float) -> dict:
    """The closed loop of Section III on ``case``, sample by sample, in plain Python.

    Per sample k (t_k = k Ts): the switches due at t_k act (payload, set-point, disturbance); measure
    y = x1 + d(t_k); the reference (y_r, y_r', y_r'') from the prefilter's state; e = y_r - y, e' = y_r' - x2;
    command u by eq. (7) and saturate it; integrate eq. (2)/(28) over [t_k, t_k+1] by one RK4 step with the
    saturated u held (zero-order hold); adapt by one forward-Euler step of eqs. (13)-(14) with e_s, phi of t_k
    and the saturated u, then project w_g; propagate the prefilter exactly over the sample.
    Returns the signals at t_k, k = 0..N (u and u_cmd for k < N; the weights before the step of sample k).
    """
    Ts = SAMPLE_TIME
    N = round(duration / Ts)
    lam1, lam2 = case.feedback
    p1, p2 = case.p_n
    lo, hi = case.u_limits
    omega = PREFILTER_OMEGA
    # exact transition of the prefilter z' = A z + [0, omega^2 r], A = [[0, 1], [-omega^2, -2 omega]] (double
    # pole at -omega): exp(A Ts) = e^(-omega Ts) [[1 + omega Ts, Ts], [-omega^2 Ts, 1 - omega Ts]], on z - [r, 0]
    E = math.exp(-omega * Ts) * np.array([[1.0 + omega * Ts, Ts], [-omega * omega * Ts, 1.0 - omega * Ts]])
    x1, x2 = case.x0
    z = np.array(case.x0, dtype=float)  # the prefilter starts at x(0): y_r(0) = x1(0), y_r'(0) = x2(0)
    w_f = np.zeros(CENTRES.size)  # w_f(0) = 0
    w_g = np.full(CENTRES.size, case.w_g0)  # w_g(0)
    out = {key: np.empty(N + 1) for key in ("x1", "x2", "y_ref", "y_measured", "e", "payload")}
    out["u_cmd"], out["u"] = np.empty(N), np.empty(N)
    out["weights"] = np.empty((N + 1, 2 * CENTRES.size))
    for k in range(N + 1):
        t = k * Ts
        m = piecewise(*case.payload, t)
        r = piecewise(*case.setpoint, t)
        y = x1 + piecewise(*case.disturbance, t)  # the measured output carries the output disturbance
        y_r, y_r1 = z
        y_r2 = -omega * omega * (y_r - r) - 2.0 * omega * y_r1  # y_r'' of the prefilter (s + omega)^2
        e, e1 = y_r - y, y_r1 - x2  # e = y_r - y and e'
        for key, value in (("x1", x1), ("x2", x2), ("y_ref", y_r), ("y_measured", y), ("e", e), ("payload", m)):
            out[key][k] = value
        out["weights"][k] = np.concatenate([w_f, w_g])
        if k == N:
            break
        phi = basis(y)  # the basis reads the measured angle
        f_hat, g_hat = w_f @ phi, w_g @ phi  # eq. (6)
        u_cmd = (-f_hat + y_r2 + lam2 * e + lam1 * e1) / g_hat  # eq. (7), y_r'' where the paper prints y_r
        u = min(max(u_cmd, lo), hi)  # actuator limit
        out["u_cmd"][k], out["u"][k] = u_cmd, u
        # plant: one classical RK4 step over [t_k, t_k+1] with u held (zero-order hold)
        x1, x2 = rk4_step(case.accel, (x1, x2), u, m, (k + 1) * Ts - t)
        # adaptation, eqs. (12)-(14): e_s = e^T p_n; w_f' = -gamma_f e_s phi, w_g' = -gamma_g e_s phi u,
        # one forward-Euler step with the saturated u; then the projection (Assumption 1): g_hat keeps its sign
        e_s = e * p1 + e1 * p2
        w_f = w_f - Ts * case.gamma_f * e_s * phi
        w_g = w_g - Ts * case.gamma_g * e_s * phi * u
        w_g = case.gain_sign * np.maximum(case.gain_sign * w_g, case.gain_bound)
        # prefilter over [t_k, t_k+1] with r held: z <- [r, 0] + exp(A Ts) (z - [r, 0])
        z = np.array([r, 0.0]) + E @ (z - np.array([r, 0.0]))
    return out


ANGLE_ATOL = 1e-9
"""Absolute tolerance on angles (rad) and angular velocities (rad/s) of the AFC's trajectories."""
SCALED_TOL = 1e-9
"""Tolerance on the input and the weights, relative to the signal's largest magnitude over the run."""


def test_p_n_is_the_last_column_of_the_lyapunov_solution():
    """p_n = [10, 1] (Section V-A) is the last column of P = [[300, 10], [10, 1]], which solves eq. (11),
    Lambda_c^T P + P Lambda_c = -Q, for lambda_1 = 20, lambda_2 = 100 and Q = diag(2000, 20)."""
    lam_c = np.array([[0.0, 1.0], [-100.0, -20.0]])  # companion form of e'' + 20 e' + 100 e = 0 (eq. 8)
    P = np.array([[300.0, 10.0], [10.0, 1.0]])
    np.testing.assert_array_equal(lam_c.T @ P + P @ lam_c, -np.diag([2000.0, 20.0]))
    assert np.all(np.linalg.eigvalsh(P) > 0) and tuple(P[:, -1]) == VA_AFC.p_n


@pytest.mark.parametrize("case", [VA_AFC, VB_AFC], ids=lambda c: c.scenario)
def test_afc_trajectory_matches_the_paper_transcription(case):
    """The AFC's first 10 s of Sections V-A and V-B (Tables I and III) equal :func:`afc_reference`.

    The engine's recorded signals at every sample t_k = k Ts, k = 0..10000: state, reference, measured output,
    error, commanded and applied input, payload and both weight vectors, against the transcription written from
    eqs. (2)/(28), (6)-(7), (12)-(14) with the paper's constants. The first 10 s hold the hardest part of each
    run: the AFC's initial adaptation from w_f = 0, w_g = g0 (V-A: max|e| 0.27 rad, u_cmd below the 2 cm limit
    in 0.4 % of the samples, so the saturation and the adaptation with the *applied* input are exercised; V-B:
    the projection w_g,i >= 1 is active in about half of the weight samples).

    Tolerances. The two computations differ only in rounding: the order of the sums, the engine's own sin and
    exp (within 2 ulp of the C library's), its recurrence for the memberships and its form (v S - F) / G of
    eq. (7), against phi = mu / sum(mu) here. The closed loop is exponentially stable, so rounding does not grow:
    measured, 2e-15 rad on the angles, 6e-15 rad/s on the velocities, 2e-14 of the largest input and 3e-14 of
    the largest weight. The tolerances are 1e-9 absolute on angles (rad) and velocities (rad/s), and 1e-9 of the
    signal's largest magnitude on the input (m or V: 3e-11 m for the arm, 2e-9 V for the servo) and the weights;
    a bound relative to each sample would be meaningless where u_cmd and w_f cross zero. That leaves five orders
    of magnitude for a re-ordered kernel, and a change of convention moves the trajectories far beyond it
    (largest difference in x1, measured by perturbing this transcription): adapting with the commanded in place
    of the applied input 2e-6 rad (V-A); gamma_f = 10.001 in place of 10, 3e-6 rad (V-A); gamma_g 1e-4 higher,
    3e-6 rad (V-B); the adaptation one sample late 2e-5 rad; an Euler prefilter 1e-4 rad; the basis at y_r in
    place of y 6e-4 rad; no projection 1.8 rad (V-B); RK2 in place of RK4 3e-6 rad and RK3 1.4e-9 rad (V-B).
    What 1e-9 does not see is the RK4 step size: two steps per sample in place of one move V-B by 7e-12 rad and
    1e-10 of the input, both being solutions of eq. (28) to far better than the tolerance.
    """
    scenario = dataclasses.replace(registry.scenario(case.scenario), duration=CHECK_DURATION)
    got = scenario.simulate("afc", record_weights=True)
    assert got.ok
    want = afc_reference(case, CHECK_DURATION)
    N = want["u"].size
    assert N == 10_000
    np.testing.assert_allclose(got.t, SAMPLE_TIME * np.arange(N + 1), rtol=0, atol=1e-12)
    np.testing.assert_array_equal(got.payload, want["payload"])
    for name, engine in (
        ("x1", got.x[:, 0]),
        ("x2", got.x[:, 1]),
        ("y_ref", got.y_ref),
        ("y_measured", got.y_measured),
        ("e", got.e),
    ):
        np.testing.assert_allclose(engine, want[name], rtol=0, atol=ANGLE_ATOL, err_msg=name)
    for name, engine in (("u", got.u[:N]), ("u_cmd", got.u_cmd[:N]), ("weights", got.weights)):
        scale = np.max(np.abs(want[name]))
        np.testing.assert_allclose(engine, want[name], rtol=0, atol=SCALED_TOL * scale, err_msg=name)
    # the last entry of u and u_cmd repeats the held value (the run's record has N + 1 samples)
    assert got.u[N] == got.u[N - 1] and got.u_cmd[N] == got.u_cmd[N - 1]
