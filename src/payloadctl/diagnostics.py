"""Diagnostics of a recorded run: the fuzzy basis along it, persistent excitation (Definition 1), the AFC's gain
estimate against the plant's, input variation, settling times and effort readings.

They back the paper's claims (:func:`payloadctl.experiments.evaluate_claims`) and its figures;
``payloadctl.experiments`` re-exports them. Nothing here imports plotting or the CLI.

Units: times in s, errors in rad, inputs in m (arm) or V (servo).
"""

from __future__ import annotations

import math

import numpy as np

from . import _validate as v
from .fuzzy import basis_table
from .scenarios import Scenario
from .simulation import SimulationResult


def basis_along(result: SimulationResult, basis, stride: int = 10) -> tuple[np.ndarray, np.ndarray]:
    """The fuzzy basis along a run's recorded states, every ``stride`` samples.

    Returns
    -------
    t : ndarray, shape (M,)
        Sample times, s.
    phi : ndarray, shape (M, rules)
        ``phi(x(t))`` evaluated at the recorded (true) states.
    """
    stride = v.positive_int("stride", stride)
    idx = np.arange(0, result.t.size, stride)
    bp = basis.parameters()
    return result.t[idx], basis_table(bp, result.x[idx])


def excitation_spectrum(
    result: SimulationResult, basis, window: float = 10.0, stride: int = 10
) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues of the windowed integral of Definition 1 (eq. 16) along a run.

    ``M(t) = integral_{t - T0}^{t} phi(x) phi(x)^T dtau`` by the rectangle rule on every ``stride``-th recorded
    (true) state; its smallest eigenvalue is :func:`persistent_excitation`.

    Parameters
    ----------
    result : SimulationResult
    basis : GaussianBasis
        The controller's basis (``AdaptiveFuzzy.basis``).
    window : float
        T0, s.
    stride : int
        Use every ``stride``-th sample.

    Returns
    -------
    t : ndarray, shape (K,)
        Window end times, s (from ``T0`` on).
    eigenvalues : ndarray, shape (K, rules)
        Ascending eigenvalues of ``M(t)``, s (phi is dimensionless).
    """
    T0 = v.positive("window", window, "s")
    t, phi = basis_along(result, basis, stride)
    held = t < result.t[-1]  # sample k stands for [t_k, t_k + dt): the final record holds no interval
    t, phi = t[held], phi[held]
    dt = t[1] - t[0] if t.size > 1 else 0.0
    W = int(round(T0 / dt)) if dt > 0 else 0
    if W < 1 or W >= t.size:
        raise ValueError(f"window={window!r} is not allowed; allowed: between one stride and the run's duration (s)")
    outer = phi[:, :, None] * phi[:, None, :] * dt
    cum = np.concatenate([np.zeros((1, *outer.shape[1:])), np.cumsum(outer, axis=0)])
    integrals = cum[W:] - cum[:-W]  # entry j: samples [j, j + W), i.e. the window ending at t[j + W - 1] + dt
    return t[W - 1 :] + dt, np.linalg.eigvalsh(integrals)


def persistent_excitation(
    result: SimulationResult, basis, window: float = 10.0, stride: int = 10
) -> tuple[np.ndarray, np.ndarray]:
    """Excitation level of Definition 1 (eq. 16): ``alpha(t) = lambda_min(integral_{t-T0}^{t} phi phi^T dtau)``.

    The basis is persistently excited with level alpha over windows of T0 when this stays >= alpha > 0.
    Arguments as :func:`excitation_spectrum`; returns the window end times (s) and alpha (s), shape (K,).
    """
    t, eig = excitation_spectrum(result, basis, window, stride)
    return t, eig[:, 0]


def gain_estimate(result: SimulationResult, scenario: Scenario, controller: str = "afc", stride: int = 10):
    """The AFC's ``g_hat(x) = w_g . phi(x)`` against the plant's true ``g(x, m(t))`` along a run.

    The run must have been recorded with ``record_weights=True``.

    Returns
    -------
    t : ndarray, shape (M,)
        s.
    g_hat, g_true : ndarray, shape (M,)
        Units of x'' per input unit (rad/s^2/m for the arm, rad/s^2/V for the servo).
    """
    if result.weights is None:
        raise ValueError("result.weights is None; allowed: a run recorded with record_weights=True")
    afc = scenario.controller(controller)
    t, phi = basis_along(result, afc.basis, stride)
    idx = np.arange(0, result.t.size, stride)
    _, w_g = afc.split_state(result.weights[idx])
    g_hat = np.einsum("ij,ij->i", w_g, phi)
    g_true = np.array([scenario.plant.g(result.x[k], result.payload[k]) for k in idx])
    return t, g_hat, g_true


def input_variation(result: SimulationResult, start: float, end: float) -> float:
    """Total variation ``sum |u_k - u_(k-1)|`` of the applied input over ``[start, end)`` s (m or V).

    The oscillation measure for the paper's claim about the disturbance at 53 s.
    """
    if not start < end:
        raise ValueError(f"start={start!r}, end={end!r} are not allowed; allowed: start < end (s)")
    u = result.u[(result.t >= start - 1e-12) & (result.t < end - 1e-12)]
    return float(np.abs(np.diff(u)).sum())


def settling_times(result: SimulationResult, changes, tolerance: float = 1e-3) -> np.ndarray:
    """Time after each set-point change until |e| stays below ``tolerance`` (rad) up to the next change, s.

    ``changes`` are the change times (s), the run's start included if it begins with a step; 0 means |e| never
    left the band; NaN means it never settled before the next change.
    """
    tol = v.positive("tolerance", tolerance, "rad")
    edges = [*sorted(float(c) for c in changes), float(result.t[-1]) + 1e-9]
    out = []
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        m = (result.t >= a - 1e-12) & (result.t < b)
        t, e = result.t[m], np.abs(result.e[m])
        outside = np.nonzero(e > tol)[0]
        if outside.size == 0:
            out.append(0.0)
        elif outside[-1] == e.size - 1:
            out.append(math.nan)
        else:
            out.append(float(t[outside[-1] + 1] - a))
    return np.array(out)


def effort_readings(result: SimulationResult) -> dict[str, float]:
    """The arm's control effort under the unit readings one might try for the paper's 361.58.

    Keys: ``m^2 s`` (integral u^2 dt, u in m: payloadctl's), ``cm^2 s`` (u in cm), ``cm s`` (integral |u| dt,
    u in cm), ``m^2 per sample`` (sum of u_k^2 without dt), ``cm^2 per sample`` (the same with u in cm).
    """
    u = result.u[:-1]
    dt = float(result.t[1] - result.t[0])
    return {
        "m^2 s": float(np.sum(u**2) * dt),
        "cm^2 s": float(np.sum((100 * u) ** 2) * dt),
        "cm s": float(np.sum(np.abs(100 * u)) * dt),
        "m^2 per sample": float(np.sum(u**2)),
        "cm^2 per sample": float(np.sum((100 * u) ** 2)),
    }
