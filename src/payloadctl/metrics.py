"""The paper's performance measures, accumulated sample by sample inside the kernel (no stored trajectory).

With samples ``t_k = k Ts``, ``k = 0..N``, ``T = N Ts``:

- ``max_abs_error``: max_k |e_k| (rad);
- ``iae``: (1/T) integral |e| dt by the trapezoidal rule (rad), the paper's normalised IAE;
- ``steady_state_error``: mean |e_k| over the samples in the last 10 % of every interval between events
  (payload change, set-point change, disturbance switch) (rad);
- ``end_error``: mean |e_k| over the last 1 s (rad);
- ``control_effort``: integral u^2 dt = sum u_k^2 Ts, exact for zero-order hold (m^2 s or V^2 s);
- ``total_variation``: sum |u_k - u_(k-1)|, a chattering measure (m or V);
- ``max_abs_state_error``, ``iae_state``, ``steady_state_error_state``, ``end_error_state``: the first four for
  the error of the plant's own output, y_r - x1 (rad);
- ``input_limit_share``: the share of the samples ``k = 0..N-1`` (0 to 1, dimensionless) at which the input sat
  at its limit (:func:`at_input_limit`: the law's command reached or passed a bound, so the applied input is the
  bound). A one-joint plant's sample counts at its input bounds (for a law of two inputs, when either input is at
  its bounds: the second one's are the plant's ``torque_limit``); an arm's joint row counts the samples at which
  that joint's torque sat at its torque limit (the arm's league takes the joint that sits there most). A command
  *at* the bound counts as well as one the limit clipped: a law that limits itself (MPC's constraint) or holds an
  input it was given clipped (a policy between its decisions) sits there as much.

The tracking error ``e = y_r - y`` is that of the **measured** output y, the paper's convention (Tables I and
III): y carries the sensor noise, the encoder quantisation and the output disturbance, so the paper's max|e| of
0.19 rad for the SMC in V-A is the 0.2 rad disturbance pulse itself. The ``*_state`` columns show how the plant
itself moved.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from ._jit import jit, jit_inline

NAMES = (
    "max_abs_error",
    "iae",
    "steady_state_error",
    "end_error",
    "control_effort",
    "total_variation",
    "max_abs_state_error",
    "iae_state",
    "steady_state_error_state",
    "end_error_state",
    "input_limit_share",
)
# accumulator layout: the measured output's error, the input, then the state's error (sharing the window counts),
# then the count of samples at the input limit
_EMAX, _IAE, _SS, _SSN, _END, _ENDN, _EFF, _TV, _UPREV, _JEV, _SMAX, _SIAE, _SSS, _SEND, _LIM, _SIZE = range(16)


@jit
def accumulator(lanes):
    """Fresh accumulators of ``lanes`` runs side by side (float64 array, shape (fields, lanes))."""
    return np.zeros((_SIZE, lanes))


@jit
def add_error(acc, l, k, N, Ts, ae, aes):
    """Account for ``|e_k|`` (measured output) and ``aes`` = |y_r - x1| (state) of lane ``l`` at sample ``k``."""
    if ae > acc[_EMAX, l]:
        acc[_EMAX, l] = ae
    if aes > acc[_SMAX, l]:
        acc[_SMAX, l] = aes
    w = 0.5 * Ts if (k == 0 or k == N) else Ts
    acc[_IAE, l] += ae * w
    acc[_SIAE, l] += aes * w


LIMIT_TOLERANCE = 1e-9
"""Relative distance to a bound (of ``1 + |bound|``) within which a command counts as at it: a solver whose
constraint is active puts its input on the bound only to rounding (MPC's QP), so that a last-bit difference
(another CPU, the plain-Python path) would otherwise move whole decisions in or out of the count."""


@jit_inline
def at_input_limit(command, lower, upper):
    """Whether the input limit ``[lower, upper]`` holds the input of ``command`` at a bound (the command reached or
    passed it, to :data:`LIMIT_TOLERANCE`; an infinite bound is never reached): the one definition of a sample at
    the limit, for ``input_limit_share`` (the one-joint loop, the arms' loop, the learning environment and the
    callers of :func:`evaluate`)."""
    lo = lower + LIMIT_TOLERANCE * (1.0 + abs(lower)) if lower > -np.inf else lower
    hi = upper - LIMIT_TOLERANCE * (1.0 + abs(upper)) if upper < np.inf else upper
    return command <= lo or command >= hi


@jit
def add_input(acc, l, k, t, ae, aes, u, Ts, ev_end, ev_ws, end_start, tol, at_limit):
    """Account for lane ``l``'s input ``u`` held over ``[t_k, t_k+1)`` and the window means at sample ``k < N``.

    ``ev_end``, ``ev_ws`` are the lane's event windows (ends and starts of their last 10 %, s); ``at_limit``
    whether the input sat at its limit at this sample (:func:`at_input_limit`).
    """
    if at_limit:
        acc[_LIM, l] += 1.0
    acc[_EFF, l] += u * u * Ts
    if k > 0:
        acc[_TV, l] += abs(u - acc[_UPREV, l])
    acc[_UPREV, l] = u
    j = int(acc[_JEV, l])
    J = ev_end.shape[0]
    while j < J - 1 and t >= ev_end[j] - tol:
        j += 1
    acc[_JEV, l] = j
    if t >= ev_ws[j] - tol:
        acc[_SS, l] += ae
        acc[_SSS, l] += aes
        acc[_SSN, l] += 1.0
    if k >= end_start:
        acc[_END, l] += ae
        acc[_SEND, l] += aes
        acc[_ENDN, l] += 1.0


@jit
def finish(acc, l, N, Ts, out):
    """Write lane ``l``'s metrics, in the order of :data:`NAMES`, into ``out`` (shape (len(NAMES),))."""
    out[0] = acc[_EMAX, l]
    out[1] = acc[_IAE, l] / (N * Ts)
    out[2] = acc[_SS, l] / acc[_SSN, l] if acc[_SSN, l] > 0 else np.nan
    out[3] = acc[_END, l] / acc[_ENDN, l] if acc[_ENDN, l] > 0 else np.nan
    out[4] = acc[_EFF, l]
    out[5] = acc[_TV, l]
    out[6] = acc[_SMAX, l]
    out[7] = acc[_SIAE, l] / (N * Ts)
    out[8] = acc[_SSS, l] / acc[_SSN, l] if acc[_SSN, l] > 0 else np.nan
    out[9] = acc[_SEND, l] / acc[_ENDN, l] if acc[_ENDN, l] > 0 else np.nan
    out[10] = acc[_LIM, l] / N


def windows(event_times, duration: float, fraction: float = 0.1) -> tuple[np.ndarray, np.ndarray]:
    """Ends of the intervals between events and the start of each interval's last ``fraction`` (s)."""
    # plain floats (a few events per run): the same IEEE operations as numpy's, without its per-call cost
    edges = [0.0, *sorted({float(t) for t in event_times if 0.0 < t < duration}), float(duration)]
    ends = edges[1:]
    starts = [b - fraction * (b - a) for a, b in zip(edges[:-1], ends, strict=True)]
    return np.array(ends), np.array(starts)


def end_start_index(duration: float, sample_time: float, window: float = 1.0) -> int:
    """First sample index of the last ``window`` seconds."""
    N = int(round(duration / sample_time))
    return max(0, N - int(round(window / sample_time)))


@dataclass(frozen=True)
class Metrics:
    """The performance measures of one run (see the module docstring for definitions).

    Parameters
    ----------
    max_abs_error, iae, steady_state_error, end_error : float
        max|e|, (1/T) integral |e| dt, |e|ss and |e|end of the measured output's error, rad.
    control_effort : float
        integral u^2 dt, m^2 s (arm) or V^2 s (servo).
    total_variation : float
        sum |u_k - u_(k-1)|, m or V.
    max_abs_state_error, iae_state, steady_state_error_state, end_error_state : float
        The same four of the plant's own error y_r - x1, rad (NaN when not computed).
    input_limit_share : float
        Share of the samples (0 to 1) at which the input sat at its limit (NaN when not computed).
    """

    max_abs_error: float
    iae: float
    steady_state_error: float
    end_error: float
    control_effort: float
    total_variation: float
    max_abs_state_error: float = float("nan")
    iae_state: float = float("nan")
    steady_state_error_state: float = float("nan")
    end_error_state: float = float("nan")
    input_limit_share: float = float("nan")

    @classmethod
    def from_array(cls, a) -> Metrics:
        return cls(*(float(x) for x in a))

    def as_array(self) -> np.ndarray:
        """The measures in the order of :data:`NAMES`, shape (len(NAMES),)."""
        return np.array([getattr(self, name) for name in NAMES])

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def evaluate(
    error, u, sample_time: float, event_times=(), fraction: float = 0.1, state_error=None, at_limit=None
) -> Metrics:
    """Metrics of given signals with the kernel's own accumulator.

    Parameters
    ----------
    error : array, shape (N + 1,)
        Tracking error of the measured output at ``t_k = k * sample_time`` (rad).
    u : array, shape (N,)
        Input held over ``[t_k, t_k+1)`` (m or V).
    sample_time : float
        Ts, s.
    event_times : sequence of float
        Times of payload, set-point and disturbance switches (s).
    fraction : float
        Share of each interval between events over which |e|ss is averaged (the paper: its last 10 %).
    state_error : array, shape (N + 1,) or None
        The error of the plant's own output, y_r - x1 (rad), for the ``*_state`` metrics (NaN when None).
    at_limit : array of bool, shape (N,), or None
        Per sample, whether the input sat at its limit (:func:`at_input_limit` of the command), for
        ``input_limit_share`` (NaN when None).

    Returns
    -------
    Metrics
        The measures of :data:`NAMES`.
    """
    e = np.asarray(error, dtype=float)
    es = np.full(e.shape, np.nan) if state_error is None else np.asarray(state_error, dtype=float)
    if es.shape != e.shape:
        raise ValueError(f"state_error has shape {es.shape}; allowed: the shape of error, {e.shape}")
    uu = np.asarray(u, dtype=float)
    N = e.size - 1
    if uu.size != N or N < 1:
        raise ValueError(f"u has {uu.size} samples; allowed: len(error) - 1 = {N} >= 1")
    lim = np.zeros(N, dtype=np.bool_) if at_limit is None else np.asarray(at_limit, dtype=np.bool_)
    if lim.shape != (N,):
        raise ValueError(f"at_limit has shape {lim.shape}; allowed: the shape of u, ({N},)")
    T = N * sample_time
    ends, starts = windows(event_times, T, fraction)
    out = np.empty(len(NAMES))
    _evaluate(e, es, uu, lim, float(sample_time), ends, starts, end_start_index(T, sample_time), out)
    if at_limit is None:
        out[NAMES.index("input_limit_share")] = np.nan
    return Metrics.from_array(out)


@jit
def _evaluate(e, es, u, lim, Ts, ends, starts, end_start, out):
    acc = accumulator(1)
    N = e.shape[0] - 1
    tol = 1e-9 * Ts
    for k in range(N + 1):
        add_error(acc, 0, k, N, Ts, abs(e[k]), abs(es[k]))
        if k < N:
            add_input(acc, 0, k, k * Ts, abs(e[k]), abs(es[k]), u[k], Ts, ends, starts, end_start, tol, lim[k])
    finish(acc, 0, N, Ts, out)
