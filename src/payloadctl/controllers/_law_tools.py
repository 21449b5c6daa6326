"""Helpers shared by the baseline laws: branch-free scalar kernels and the Python-side checks of their fields."""

from __future__ import annotations

import math
from math import comb

import numpy as np

from .. import _validate as v
from .._jit import jit_inline


@jit_inline
def sat(s):
    """Saturation ``sat(s) = min(max(s, -1), 1)`` (a select, no branch)."""
    return min(max(s, -1.0), 1.0)


@jit_inline
def sgn(s):
    """Sign with ``sgn(0) = 0`` (two selects, no branch)."""
    return (1.0 if s > 0.0 else 0.0) - (1.0 if s < 0.0 else 0.0)


def surface_coefficients(order: int, slope: float) -> np.ndarray:
    """``c_i = C(n-1, i) lambda^(n-1-i)`` of ``sigma = (d/dt + lambda)^(n-1) e = sum_i c_i e^(i)``, shape (n,)."""
    return np.array([comb(order - 1, i) * slope ** (order - 1 - i) for i in range(order)], dtype=float)


def pole_feedback(order: int, bandwidth: float) -> tuple[float, ...]:
    """``(lambda_1, ..., lambda_n)`` of ``(s + w)^n``: ``lambda_k = C(n, k) w^k``, every pole at ``-w``."""
    return tuple(float(x) for x in surface_coefficients(order + 1, bandwidth)[::-1][1:])


def repeated_pole(feedback) -> float | None:
    """w > 0 if ``feedback`` is ``(s + w)^n`` to rounding (as :func:`pole_feedback` makes it), else None."""
    w = feedback[0] / len(feedback)
    if not w > 0 or not np.allclose(pole_feedback(len(feedback), w), feedback, rtol=1e-12, atol=0.0):
        return None
    return float(w)


def error_gains(feedback) -> np.ndarray:
    """``k_i`` of ``v = y_r^(n) + sum_i k_i e^(i)`` from ``(lambda_1, ..., lambda_n)``: ``k_i = lambda_(n-i)``."""
    return np.asarray(feedback, dtype=float)[::-1].copy()


def hurwitz_feedback(name: str, feedback) -> tuple[float, ...]:
    """``feedback`` as a tuple of floats, or raise unless ``s^n + lambda_1 s^(n-1) + ... + lambda_n`` is Hurwitz."""
    try:
        lam = np.atleast_1d(np.asarray(feedback, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"{name}={feedback!r} is not allowed; allowed: a tuple of finite numbers") from None
    if lam.ndim != 1 or lam.size == 0 or not np.all(np.isfinite(lam)):
        raise ValueError(f"{name}={feedback!r} is not allowed; allowed: a non-empty tuple of finite numbers")
    if np.any(np.real(np.roots(np.r_[1.0, lam])) >= 0):
        raise ValueError(f"{name}={feedback!r} is not allowed; allowed: coefficients of a Hurwitz polynomial")
    return tuple(float(x) for x in lam)


def check_model_plant(name: str, plant, order: int) -> None:
    """Raise unless ``plant`` is a plant object of the given order (a law's model of the plant)."""
    if plant is None or not hasattr(plant, "kind") or not hasattr(plant, "parameters"):
        raise ValueError(f"{name}={plant!r} is not allowed; allowed: a plant (DelftArm, DCServo, InputAffinePlant)")
    if plant.order != order:
        raise ValueError(f"{name} has order {plant.order}; allowed: {order} (the controller's order)")


def check_model_payload(name: str, value: float, model) -> float:
    """Return ``value`` (kg) as float, or raise naming ``name`` if it is negative, or 0 kg for a model plant that
    divides by the payload (the Delft arm)."""
    m = v.nonnegative(name, value, "kg")
    if m == 0.0 and model is not None:
        try:
            model.check_payload(0.0)
        except ValueError as exc:
            reason = str(exc).split(": ", 1)[-1]
            raise ValueError(
                f"{name}={value!r} is not allowed with the model {type(model).__name__}: {reason}"
            ) from None
    return m


def fuzzy_for_plant(law: str, plant, point) -> dict:
    """The fields the fuzzy laws' defaults for a plant of one's own derive from it (``point``: its
    :class:`~payloadctl.lawspec.PlantPoint`): 11 memberships over its stated x1 range, the sign of g from g0,
    g's weights starting at g0 and bounded below by ``0.2 |g0|``; order 2 (the paper's error dynamics and
    Lyapunov Q). The learning rates keep the class defaults (not derived: tune them)."""
    from ..fuzzy import GaussianBasis

    point.require_order(law, 2, plant.order)
    lo, hi = point.require_angle_range(law)
    return dict(basis=GaussianBasis.evenly_spaced(lo, hi, 11, (hi - lo) / 10, 0, True), gain_sign=point.gain_sign,
                gain_bound=0.2 * abs(point.g0), initial_f_weights=0.0, initial_g_weights=point.g0)  # fmt: skip


def nonzero(name: str, value: float, unit: str = "") -> float:
    """Return ``value`` as float, or raise if it is not a finite number != 0."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name}={value!r} is not a number; allowed: a finite number != 0 {unit}".rstrip()) from None
    if not math.isfinite(v) or v == 0.0:
        raise ValueError(f"{name}={value!r} is not allowed; allowed: a finite number != 0 {unit}".rstrip())
    return v


def nominal_point(plant, payload: float | None = None, state=None) -> tuple[np.ndarray, float]:
    """A plant's nominal state (x1 = pi/2 for the arm's range, else zeros) and payload (kg) for a design."""
    n = plant.order
    if state is None:
        x = np.zeros(n)
        if type(plant).__name__.startswith("DelftArm"):
            x[0] = math.pi / 2
    else:
        x = np.asarray(state, dtype=float).reshape(-1)
        if x.size != n:
            raise ValueError(f"state={state!r} has {x.size} components; allowed: {n} (the plant's order)")
    if payload is None:
        rng = getattr(plant, "payload_range", None)
        payload = 0.5 * (rng[0] + rng[1]) if rng is not None else plant.default_payload
    return x, float(payload)
