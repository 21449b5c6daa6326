"""What a learned policy sees and how its action becomes the plant input: one definition for training and the loop.

The vectorised environment (:mod:`payloadctl.learning.vector_env`) and the policy law
(:mod:`payloadctl.controllers.policy`) both call the kernels of this module, so a policy sees in the loop exactly
the numbers it was trained on. The policy decides every ``hold`` samples and its input is held in between (a
zero-order hold at ``hold * Ts``); at each decision it sees ``D = 5 + 2 H`` numbers, each squashed into (-1, 1)
by ``softsign(v) = v / (1 + |v|)`` (bounded, no transcendental function in the loop):

============  ===============================================  ==============================
entry         quantity                                         scale (field of ObservationSpec)
============  ===============================================  ==============================
0             tracking error ``e = y_r - y`` (measured y)      ``error_scale`` rad
1             error rate ``e' = y_r' - x2`` (measured x2)      ``rate_scale`` rad/s
2             reference position ``y_r - centre``              ``position_scale`` rad
3             reference acceleration ``y_r''``                 ``acceleration_scale`` rad/s^2
4             sum of e over the decisions (clipped)            ``integral_scale`` rad
5 .. 4+H      the last H actions (normalised), newest first    none: already in [-1, 1]
5+H .. 4+2H   the last H error entries (entry 0), newest       none: already in (-1, 1)
============  ===============================================  ==============================

The history lets a policy infer the payload (the input it took to hold the error it saw), as history-conditioned
policies do (RMA). The action ``a`` in [-1, 1] maps to ``u = u_mid + u_half a`` with ``u_mid``, ``u_half`` the
middle and half-width of the plant's input limits (the arm's [0.02, 0.20] m: 0.11 +- 0.09 m).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from .._jit import jit_inline

BASE = 5
"""Entries of an observation before the histories."""

# layout of the packed observation parameters (``ObservationSpec.packed``)
HOLD, HISTORY, E_SCALE, V_SCALE, Y_SCALE, Y_CENTRE, A_SCALE, I_SCALE, I_LIMIT, U_MID, U_HALF = range(11)
PACKED = 11

# layout of the observation state (``ObservationSpec.initial_state``): sample counter within a hold, the sum of the
# errors (rad), then H past actions and H past error entries, and the input held until the next decision (m or V)
COUNT, INTEGRAL = 0, 1


@jit_inline
def held_row(history):
    """Row of the held input in the observation state of history ``history``."""
    return 2 + 2 * history


@dataclass(frozen=True)
class ObservationSpec:
    """Scaling and history of a learned policy's observation, and its decision interval.

    Parameters
    ----------
    hold : int
        Samples per decision, >= 1: the policy's input is held over ``hold * Ts`` s.
    history : int
        H >= 0, past actions and past error entries in the observation.
    error_scale : float
        rad, > 0: ``e`` at which entry 0 is 0.5.
    rate_scale : float
        rad/s, > 0.
    position_scale : float
        rad, > 0.
    position_centre : float
        rad: the reference position that maps to 0.
    acceleration_scale : float
        rad/s^2, > 0.
    integral_scale : float
        rad, > 0: scale of the sum of the errors at the decisions (a discrete integral, ``int e dt / (hold Ts)``).
    integral_limit : float
        rad, > 0: the sum is clipped to +- this (anti-windup).
    input_min, input_max : float
        The plant's input limits (m or V), ``input_min < input_max``: the action's range.
    """

    hold: int = 10
    history: int = 4
    error_scale: float = 0.05
    rate_scale: float = 0.5
    position_scale: float = 1.0
    position_centre: float = math.pi / 2
    acceleration_scale: float = 2.0
    integral_scale: float = 1.0
    integral_limit: float = 20.0
    input_min: float = 0.02
    input_max: float = 0.20

    def __post_init__(self) -> None:
        v.positive_int("hold", self.hold)
        if isinstance(self.history, bool) or not isinstance(self.history, int) or not 0 <= self.history <= 64:
            raise ValueError(f"history={self.history!r} is not allowed; allowed: an integer in [0, 64]")
        for name, unit in (
            ("error_scale", "rad"),
            ("rate_scale", "rad/s"),
            ("position_scale", "rad"),
            ("acceleration_scale", "rad/s^2"),
            ("integral_scale", "rad"),
            ("integral_limit", "rad"),
        ):
            v.positive(name, getattr(self, name), unit)
        v.finite("position_centre", self.position_centre)
        lo, hi = v.finite("input_min", self.input_min), v.finite("input_max", self.input_max)
        if not lo < hi:
            raise ValueError(f"input_min={lo!r}, input_max={hi!r} is not allowed; allowed: input_min < input_max")

    @classmethod
    def for_plant(cls, plant, **changes) -> ObservationSpec:
        """The default spec with the input limits of ``plant`` (and the servo's centre 0 rad, its angles wider).

        Parameters
        ----------
        plant : plant object
            Has ``input_min`` and ``input_max``.
        **changes
            Other fields.

        Returns
        -------
        ObservationSpec
        """
        base: dict = dict(input_min=float(plant.input_min), input_max=float(plant.input_max))
        if type(plant).__name__ == "DCServo":
            base.update(position_centre=math.pi / 2, position_scale=1.0, rate_scale=1.0, acceleration_scale=5.0)
        base.update(changes)
        return cls(**base)

    @property
    def size(self) -> int:
        """D = 5 + 2 H, entries of an observation."""
        return BASE + 2 * self.history

    @property
    def state_size(self) -> int:
        """Entries of the observation state: counter, integral, 2 H histories, the held action."""
        return 2 + 2 * self.history + 1

    def packed(self) -> np.ndarray:
        """The spec as the kernels read it (:data:`PACKED` floats)."""
        lo, hi = float(self.input_min), float(self.input_max)
        return np.array(
            [
                self.hold, self.history, self.error_scale, self.rate_scale, self.position_scale,
                self.position_centre, self.acceleration_scale, self.integral_scale, self.integral_limit,
                0.5 * (lo + hi), 0.5 * (hi - lo),
            ],
            dtype=float,
        )  # fmt: skip

    def initial_state(self) -> np.ndarray:
        """The observation state at the start of a run: zeros (no history, no integral, action 0)."""
        return np.zeros(self.state_size)

    def to_dict(self) -> dict:
        """The fields as plain data (written beside a policy's weights)."""
        return {k: getattr(self, k) for k in self.__dataclass_fields__}


@jit_inline
def softsign(value):
    """``value / (1 + |value|)``, in (-1, 1)."""
    return value / (1.0 + abs(value))


@jit_inline
def integral_next(p, p0, s, s0, e, l, L):
    """The sum of the errors after a decision with error ``e`` (rad), clipped to +- ``integral_limit``.

    Every array is lane-flat (row ``j`` of lane ``l`` of ``L`` at ``[j * L + l]``): ``p`` holds the packed spec
    from row ``p0``, ``s`` the observation state from row ``s0``.
    """
    limit = p[(p0 + I_LIMIT) * L + l]
    value = s[(s0 + INTEGRAL) * L + l] + e
    return min(max(value, -limit), limit)


@jit_inline
def features(p, p0, s, s0, xm, ref, out, o0, l, L):
    """Write lane ``l``'s observation into rows ``o0 .. o0 + D - 1`` of ``out`` (see the module docstring).

    ``xm`` the measured state (rows x1, x2), ``ref`` the reference (rows y_r, y_r', y_r''); ``p``, ``s`` as
    :func:`integral_next`. Reads only: the state advances in :func:`advance`.
    """
    H = int(p[(p0 + HISTORY) * L + l])
    e = ref[l] - xm[l]
    out[o0 * L + l] = softsign(e / p[(p0 + E_SCALE) * L + l])
    out[(o0 + 1) * L + l] = softsign((ref[L + l] - xm[L + l]) / p[(p0 + V_SCALE) * L + l])
    out[(o0 + 2) * L + l] = softsign((ref[l] - p[(p0 + Y_CENTRE) * L + l]) / p[(p0 + Y_SCALE) * L + l])
    out[(o0 + 3) * L + l] = softsign(ref[2 * L + l] / p[(p0 + A_SCALE) * L + l])
    integral = integral_next(p, p0, s, s0, e, l, L)
    out[(o0 + 4) * L + l] = softsign(integral / p[(p0 + I_SCALE) * L + l])
    for j in range(2 * H):
        out[(o0 + BASE + j) * L + l] = s[(s0 + 2 + j) * L + l]


@jit_inline
def action_input(p, p0, a, l, L):
    """The plant input (m or V) of action ``a``, clipped to [-1, 1] first."""
    return p[(p0 + U_MID) * L + l] + p[(p0 + U_HALF) * L + l] * min(max(a, -1.0), 1.0)


@jit_inline
def advance(p, p0, s, s0, xm, ref, u, l, L):
    """After a decision: the integral takes this decision's error, the histories take the applied input ``u`` (m or
    V, normalised to an action) and this decision's error entry, newest first. Every ``hold`` samples."""
    H = int(p[(p0 + HISTORY) * L + l])
    e = ref[l] - xm[l]
    s[(s0 + INTEGRAL) * L + l] = integral_next(p, p0, s, s0, e, l, L)
    for j in range(H - 1, 0, -1):
        s[(s0 + 2 + j) * L + l] = s[(s0 + 1 + j) * L + l]
        s[(s0 + 2 + H + j) * L + l] = s[(s0 + 1 + H + j) * L + l]
    if H > 0:
        s[(s0 + 2) * L + l] = (u - p[(p0 + U_MID) * L + l]) / p[(p0 + U_HALF) * L + l]
        s[(s0 + 2 + H) * L + l] = softsign(e / p[(p0 + E_SCALE) * L + l])
