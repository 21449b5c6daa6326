"""Feasibility: can a plant hold its payload at its set-point with an admissible input at all?

A run that diverges because the (perturbed) plant cannot hold its heaviest payload with any input inside
``[input_min, input_max]`` is *infeasible*: physics forbids it, and no controller is to blame. These pure
functions read the input-affine form ``x^(n) = f(x, m) + g(x, m) u`` of a plant (its ``f`` and ``g`` methods)
at rest, ``x = (setpoint, 0, ..., 0)``:

- :func:`hold_input`: the constant input ``u = -f(x) / g(x)`` that holds the plant at rest;
- :func:`feasible`: whether every piece of a run's payload and set-point schedules can be held;
- :func:`largest_holdable_payload`: the heaviest payload the actuator limits can hold at a set-point.

For the Delft arm (eq. 2) the hold input is ``m g L / (K r)`` at every angle in (0, pi), 0.0921 m per kg with
the paper's constants, so the limit ``u_max = 0.20 m`` holds at most 2.17 kg; for the DC servo (eq. 28) it is
``m_L g L R sin(x1) / K``.
"""

from __future__ import annotations

import math

import numpy as np

from ._jit import jit
from .plants import GENERIC as _GENERIC
from .plants import plant_fg as _plant_fg
from .schedules import Schedule

_SEARCH_LOW, _SEARCH_HIGH = 1e-6, 1e6  # payloads searched by largest_holdable_payload, kg


def _rest_state(plant, setpoint: float) -> np.ndarray:
    x = np.zeros(int(plant.order))
    x[0] = float(setpoint)
    return x


def hold_input(plant, payload: float, setpoint: float) -> float:
    """Constant input that holds ``plant`` at rest at ``x1 = setpoint`` with ``payload``.

    ``u = -f(x, m) / g(x, m)`` at ``x = (setpoint, 0, ..., 0)`` (all higher derivatives zero), from the
    plant's input-affine form.

    Parameters
    ----------
    plant : plant object
        Any plant with ``order``, ``f(x, payload)`` and ``g(x, payload)`` (every plant of
        :mod:`payloadctl.plants`; :class:`~payloadctl.plants.DelftArmFull` with zero torque, as the arm).
    payload : float
        m, kg, > 0.
    setpoint : float
        x1 to hold, state units (rad for the arm and the servo).

    Returns
    -------
    float
        The hold input in the plant's input unit (m for the arm, V for the servo); NaN where ``g(x) = 0`` (no
        control authority there, e.g. the arm at x1 = 0 or pi).

    Raises
    ------
    ValueError
        For a payload that is not a finite number >= 0 (or 0 kg on a plant that divides by it, the
        :class:`~payloadctl.plants.DelftArm`) or a set-point that is not finite.
    """
    return _hold(plant, _parameters(plant), payload, setpoint)


def _parameters(plant):
    """A built-in plant's parameter vector (its ``f``, ``g`` are ``plant_fg`` of it); None for a user plant."""
    return None if getattr(plant, "kind", _GENERIC) == _GENERIC else plant.parameters()


def _hold(plant, params, payload, setpoint) -> float:
    """:func:`hold_input`, with the built-in plant's parameters ``params`` packed once by the caller."""
    m = _payload(payload)
    if m == 0.0:
        plant.check_payload(m)  # a plant that divides by the payload refuses 0 kg by name
    if not math.isfinite(float(setpoint)):
        raise ValueError(f"setpoint={setpoint!r} is not allowed; allowed: a finite number (state units)")
    if params is not None:  # a built-in plant: the compiled hold input its runs' pieces use
        return float(_holds(plant.kind, params, np.array([float(setpoint)]), np.array([m]), plant.order)[0])
    x = _rest_state(plant, setpoint)
    f, g = float(plant.f(x, m)), float(plant.g(x, m))
    if g == 0.0 or not math.isfinite(g):
        return float("nan")
    return -f / g


def _payload(payload) -> float:
    try:
        m = float(payload)
    except (TypeError, ValueError):
        raise ValueError(f"payload={payload!r} is not a number; allowed: a finite number >= 0 (kg)") from None
    if not (math.isfinite(m) and m >= 0.0):
        raise ValueError(f"payload={payload!r} is not allowed; allowed: a finite number >= 0 (kg)")
    return m


def admissible(plant, u: float) -> bool:
    """Whether the input ``u`` lies within ``[plant.input_min, plant.input_max]`` (False for NaN).

    Parameters
    ----------
    plant : plant object
        Any plant with ``input_min`` and ``input_max`` (its input unit: m for the arm, V for the servo).
    u : float
        The input, in the plant's input unit.

    Returns
    -------
    bool
    """
    return bool(plant.input_min <= u <= plant.input_max)


def _pieces(payload: Schedule, setpoint: Schedule, duration: float) -> list[tuple[float, float, float]]:
    """``(start, payload, setpoint)`` of every interval of ``[0, duration)`` on which both schedules are constant."""
    # one merge of the two schedules' switching times (each starts at 0, strictly increasing); values are
    # right-continuous (Schedule.__call__): a piece starting at t takes the values that hold from t on
    pt, pv, st, sv = payload.times, payload.values, setpoint.times, setpoint.values
    P, R = len(pt), len(st)
    i = j = 0
    t = 0.0
    out = []
    while True:
        while i + 1 < P and pt[i + 1] <= t:
            i += 1
        while j + 1 < R and st[j + 1] <= t:
            j += 1
        out.append((t, float(pv[i]), float(sv[j])))
        t = min(pt[i + 1] if i + 1 < P else math.inf, st[j + 1] if j + 1 < R else math.inf)
        if not t < duration:
            return out


def feasible(plant, payload, setpoint, duration: float) -> bool:
    """Whether every constant piece of a run can be held with an admissible input.

    True when, on every interval of ``[0, duration)`` on which the payload and the set-point schedules are both
    constant, :func:`hold_input` lies within ``[plant.input_min, plant.input_max]``.

    Parameters
    ----------
    plant : plant object
        As :func:`hold_input`; ``input_min``, ``input_max`` in its input unit.
    payload : float or Schedule
        Payload schedule, kg (a float is a constant schedule).
    setpoint : float or Schedule
        Set-point schedule, state units (rad).
    duration : float
        T, s, > 0: only pieces starting before T count.

    Returns
    -------
    bool
        False as soon as one piece needs an input outside the limits or has no authority (NaN hold input).
    """
    if not (math.isfinite(float(duration)) and float(duration) > 0.0):
        raise ValueError(f"duration={duration!r} is not allowed; allowed: a finite number > 0 (s)")
    return _feasible(plant, _piece_holds(plant, payload, setpoint, duration))


def _piece_holds(plant, payload, setpoint, duration: float) -> list[float]:
    """The hold input of every constant piece of a run (see :func:`feasible`), in order."""
    pay = Schedule.coerce("payload", payload)
    ref = Schedule.coerce("setpoint", setpoint)
    params = _parameters(plant)
    pieces = _pieces(pay, ref, float(duration))
    if params is None:  # a user plant's own f and g, in Python
        return [_hold(plant, params, m, r) for _, m, r in pieces]
    masses = [m for _, m, _ in pieces]
    lightest = _payload(min(masses))  # raises for a negative one (a Schedule's values are finite)
    if lightest == 0.0:
        plant.check_payload(lightest)  # a plant that divides by the payload refuses 0 kg by name
    return _holds(plant.kind, params, np.array([r for _, _, r in pieces]), np.array(masses), plant.order).tolist()


@jit
def _holds(kind, p, setpoints, masses, n):
    """:func:`hold_input` of a built-in plant (parameters ``p``) at every ``(setpoints[j], masses[j])``, in one
    compiled call: ``-f / g`` of ``plant_fg`` at rest, NaN where ``g`` is 0 or not finite (no authority)."""
    out = np.empty(setpoints.size)
    x = np.zeros(n)
    for j in range(setpoints.size):
        x[0] = setpoints[j]
        f, g = _plant_fg(kind, p, x, 0, 1, masses[j])
        out[j] = np.nan if g == 0.0 or not math.isfinite(g) else -f / g
    return out


def _feasible(plant, holds: list[float]) -> bool:
    """:func:`feasible` from the pieces' hold inputs."""
    return all(admissible(plant, u) for u in holds)


def largest_holdable_payload(plant, setpoint: float) -> float:
    """Heaviest payload the actuator limits can hold at rest at ``x1 = setpoint``, kg.

    Found by bisection on the upper edge of the feasible payloads, between 1e-6 and 1e6 kg on a log grid, to a
    relative precision of 1e-12 (exact for the built-in plants, whose hold input is linear in the payload).

    Parameters
    ----------
    plant : plant object
        As :func:`hold_input`.
    setpoint : float
        x1, state units (rad).

    Returns
    -------
    float
        kg; ``inf`` when even 1e6 kg can be held (e.g. the servo at sin(x1) = 0), NaN when no payload in
        [1e-6, 1e6] kg can.
    """

    def ok(m: float) -> bool:
        return admissible(plant, hold_input(plant, m, setpoint))

    grid = np.geomspace(_SEARCH_LOW, _SEARCH_HIGH, 241)  # 20 points per decade
    good = np.array([ok(float(m)) for m in grid])
    if not good.any():
        return float("nan")
    last = int(np.flatnonzero(good)[-1])
    if last == grid.size - 1:
        return float("inf")
    lo, hi = float(grid[last]), float(grid[last + 1])
    while hi - lo > 1e-12 * hi:
        mid = 0.5 * (lo + hi)
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def variation_feasible(scenario, variation: dict) -> bool:
    """:func:`feasible` for one Monte Carlo variation of ``scenario`` (its true, possibly perturbed, plant).

    Parameters
    ----------
    scenario : Scenario
        The base scenario: its duration, and the plant, payload and set-point the variation does not replace.
    variation : dict
        One entry of :func:`payloadctl.montecarlo.variations` (keys ``plant``, ``payload``, ``setpoint``, ...).

    Returns
    -------
    bool
        Whether the variation's true plant can hold every piece of its schedules.
    """
    return feasible(*_variation_run(scenario, variation))


def _variation_run(scenario, variation: dict) -> tuple:
    """``(plant, payload, setpoint, duration)`` of one variation: its own where it has them, else the scenario's."""
    return (
        variation.get("plant", scenario.plant),
        variation.get("payload", scenario.payload),
        variation.get("setpoint", scenario.setpoint),
        scenario.duration,
    )


def load_ratio(plant, payload, setpoint, duration: float) -> float:
    """Largest use of the actuator range a run needs just to hold its payloads (1 = the feasibility limit).

    The maximum over the constant pieces of ``[0, duration)`` of ``u_hold / input_max`` (for ``u_hold >= 0``) or
    ``u_hold / input_min`` (for ``u_hold < 0``). For the built-in plants, whose hold input is proportional to the
    payload, it is the payload over the largest holdable payload at that set-point (:func:`largest_holdable_payload`):
    the arm's 2.17 kg over 2.17 kg is 1. ``inf`` for a piece without authority or outside a one-sided range.

    Parameters
    ----------
    plant, payload, setpoint, duration :
        As :func:`feasible`.

    Returns
    -------
    float
        Dimensionless, >= 0.
    """
    return _load_ratio(plant, _piece_holds(plant, payload, setpoint, duration))


def _load_ratio(plant, holds: list[float]) -> float:
    """:func:`load_ratio` from the pieces' hold inputs."""
    worst = 0.0
    for u in holds:
        limit = plant.input_max if u >= 0 else plant.input_min
        if math.isnan(u) or limit == 0 or (u != 0 and math.copysign(1.0, limit) != math.copysign(1.0, u)):
            return float("inf")
        worst = max(worst, u / limit)
    return worst


def variation_load_ratio(scenario, variation: dict) -> float:
    """:func:`load_ratio` of one Monte Carlo variation of ``scenario`` (its true plant).

    Parameters
    ----------
    scenario, variation :
        As :func:`variation_feasible`.

    Returns
    -------
    float
        Dimensionless, >= 0 (1 = the feasibility limit).
    """
    return load_ratio(*_variation_run(scenario, variation))


def variation_load_and_feasibility(scenario, variation: dict) -> tuple[float, bool]:
    """``(variation_load_ratio, variation_feasible)`` of one variation, its pieces' hold inputs computed once.

    Parameters
    ----------
    scenario, variation :
        As :func:`variation_feasible`.

    Returns
    -------
    (float, bool)
        The load ratio (dimensionless, 1 = the feasibility limit) and the feasibility.
    """
    run = _variation_run(scenario, variation)
    holds = _piece_holds(*run)
    return _load_ratio(run[0], holds), _feasible(run[0], holds)
