"""What a control law is to the package: one :class:`LawSpec`, declared in the law's own module.

A law module (``payloadctl/controllers/pid.py``, or a module of another distribution) holds the law's kernels, its
frozen parameter dataclass and one spec: its name, its class, the instance a scenario carries for a plant, its
default tuning search space and, if it runs on the arms, how it is built for each joint (:class:`ArmUse`). The
package collects the specs from one list, :data:`payloadctl.laws.LAWS` (plus the ``payloadctl.laws`` entry
points); every table of laws (the registry's controllers, the paper scenarios' controllers, the tuning spaces, the
arm controllers and their spaces, the CLI's choices) derives from it. This module imports only the plants, so a
law module can import it without a circle.
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from .plants import DCServo, DelftArm

STRUCTURES = ("decentralised", "computed_torque", "gravity_compensation", "adaptive_computed_torque")
"""How an arm's joint laws become torques (``payloadctl.arms.Structure`` by lower-case name)."""

_NAME = re.compile(r"[a-z][a-z0-9_]*$")


@dataclass(frozen=True)
class Range:
    """Bounds of one tunable field.

    Parameters
    ----------
    low, high : float
        Inclusive bounds, the field's SI unit; ``low < high``, both finite, of one sign on a log scale (``low > 0``
        or ``high < 0``).
    log : bool
        Sample the logarithm of the field's magnitude uniformly (for gains spanning decades).
    signed : bool
        The bounds are of the magnitude (``low >= 0``) and the field takes the sign of the scenario's value
        (:func:`payloadctl.tuning.search_space` resolves it to an ordinary range).
    """

    low: float
    high: float
    log: bool = False
    signed: bool = False

    def check(self, name: str) -> None:
        """Raise ValueError naming ``name`` for bounds that are not finite, not ordered, or of two signs on log.

        Parameters
        ----------
        name : str
            The field's name in the message (``smc.gain``).
        """
        lo, hi = self.low, self.high
        numbers = isinstance(lo, int | float) and isinstance(hi, int | float)
        if not (numbers and math.isfinite(lo) and math.isfinite(hi)):
            raise ValueError(f"space {name}=[{lo!r}, {hi!r}] is not allowed; allowed: finite bounds")
        if not lo < hi:
            raise ValueError(f"space {name}=[{lo!r}, {hi!r}] is not allowed; allowed: low < high")
        if self.log and not (lo > 0 or hi < 0):
            raise ValueError(
                f"space {name}=[{lo!r}, {hi!r}] on a log scale is not allowed; allowed: low > 0 or high < 0"
            )
        if self.signed and lo < 0:
            raise ValueError(f"space {name}=[{lo!r}, {hi!r}] is signed; allowed: bounds of the magnitude, low >= 0")

    @property
    def mirrored(self) -> bool:
        """A log range of negative bounds: the sampler draws the magnitude (see ``payloadctl.tuning.mirror``)."""
        return self.log and self.high < 0

    def to_dict(self) -> dict:
        """The bounds as plain data, ``{"low", "high", "log"}`` (the study's configuration fingerprint).

        Returns
        -------
        dict
        """
        return {"low": float(self.low), "high": float(self.high), "log": bool(self.log)}


@dataclass(frozen=True)
class ArmUse:
    """How a law runs on a serial arm: one instance per joint and the structure around them.

    Parameters
    ----------
    joint_laws : callable
        ``joint_laws(inertias, torque_limits, design) -> tuple`` of one law instance per joint: ``inertias`` the
        joint inertias ``J_i = M_ii(q_home, m_nominal)`` (kg m^2), ``torque_limits`` the joints' limits (N m), both
        arrays of one entry per joint, ``design`` an ``payloadctl.arms.ArmDesign`` (the knobs in rad/s, ...).
    structure : str
        One of :data:`STRUCTURES`: ``decentralised`` (each output is its joint's torque, N m),
        ``computed_torque`` (outputs are accelerations, rad/s^2), ``gravity_compensation`` (torque plus g(q, m)) or
        ``adaptive_computed_torque`` (outputs are feedback torques, N m, plus the model torque of the links and of
        an adapted payload; the joint laws are ``payloadctl.controllers.adaptive_ct.SlotineLi``).
    nominal_model : bool
        The structure's arm model takes the case's nominal payload (True) or the true one, an oracle (False);
        unused by ``decentralised`` and ``adaptive_computed_torque``.
    space : mapping of str to Range
        Default search space of the arm controller's design knobs (``bandwidth``, ...).
    adaptation : callable or None
        ``adaptation(arm, home, inertias, design) -> PayloadAdaptation`` (``payloadctl.controllers.adaptive_ct``):
        the arm's adaptation law (``home`` the home pose, rad), given for ``adaptive_computed_torque`` and only for
        it.
    """

    joint_laws: Callable[..., tuple]
    structure: str = "decentralised"
    nominal_model: bool = False
    space: Mapping[str, Range] = field(default_factory=dict)
    adaptation: Callable[..., Any] | None = None

    def __post_init__(self) -> None:
        if not callable(self.joint_laws):
            raise ValueError(f"joint_laws={self.joint_laws!r} is not allowed; allowed: a callable")
        if self.structure not in STRUCTURES:
            raise ValueError(f"structure={self.structure!r} is not allowed; allowed: {', '.join(STRUCTURES)}")
        adaptive = self.structure == "adaptive_computed_torque"
        if adaptive != (self.adaptation is not None) or not (self.adaptation is None or callable(self.adaptation)):
            raise ValueError(
                f"adaptation={self.adaptation!r} with structure={self.structure!r} is not allowed; allowed: a callable "
                "for adaptive_computed_torque, None for the other structures"
            )
        _check_space(self.space)


@dataclass(frozen=True)
class LawSpec:
    """Everything the package needs to know of one control law, besides its kernels.

    Parameters
    ----------
    name : str
        The law's short name (``pid``): lower case, digits and ``_``; unique among every law, one-joint and arm
        (:mod:`payloadctl.laws` refuses a second spec of a name when it collects them).
    cls : type
        The law's frozen parameter dataclass (its ``kernels`` property gives the kernel module).
    default : callable or None
        ``default(plant) -> instance or None``: the instance a scenario of ``plant`` carries under ``name`` (the
        paper scenarios ``paper_va`` and ``paper_vb`` call it with ``DelftArm()`` and ``DCServo()``), None for a
        plant the law has no default for. None: the law has no one-joint form (an arm structure only).
    space : mapping of str to Range
        Default tuning search space of the one-joint law (field -> Range, SI units); empty: none (``tune`` then
        needs ``--space``).
    arm : ArmUse or None
        How the law runs on every joint of an arm (``payloadctl.arms``); None: not an arm controller.
    actuated : callable or None
        ``actuated(actuator) -> {field: value}``: the fields of the law's instance that follow the scenario's
        actuator (a :class:`payloadctl.Actuator`; the ideal ``Actuator()`` for a scenario without one), set by
        :func:`payloadctl.laws.behind_actuator` where a scenario gets its actuator (``mpc``: its ``rate_limit``,
        the actuator's slew-rate limit ``rate_limit``). None: no field follows the actuator.
    """

    name: str
    cls: type
    default: Callable[[Any], Any] | None
    space: Mapping[str, Range] = field(default_factory=dict)
    arm: ArmUse | None = None
    actuated: Callable[[Any], Mapping[str, Any]] | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise ValueError(f"name={self.name!r} is not allowed; allowed: lower case, digits and _, e.g. 'pid'")
        if not isinstance(self.cls, type):
            raise ValueError(f"law {self.name!r}: cls={self.cls!r} is not allowed; allowed: a class")
        if self.default is not None and not callable(self.default):
            raise ValueError(f"law {self.name!r}: default={self.default!r} is not allowed; allowed: a callable")
        if self.actuated is not None and not callable(self.actuated):
            raise ValueError(
                f"law {self.name!r}: actuated={self.actuated!r} is not allowed; allowed: a callable or None"
            )
        if self.arm is not None and not isinstance(self.arm, ArmUse):
            raise ValueError(f"law {self.name!r}: arm={self.arm!r} is not allowed; allowed: an ArmUse or None")
        if self.default is None and self.arm is None:
            raise ValueError(f"law {self.name!r} has no default and no arm use; allowed: at least one of them")
        _check_space(self.space)

    def instance(self, plant) -> Any:
        """The law's default instance for ``plant``, or None (no default for that plant, or an arm-only law).

        Parameters
        ----------
        plant : plant object

        Returns
        -------
        controller or None
        """
        return None if self.default is None else self.default(plant)


def _check_space(space) -> None:
    if not isinstance(space, Mapping) or not all(isinstance(r, Range) for r in space.values()):
        raise ValueError(f"space={space!r} is not allowed; allowed: a mapping of field name to Range")


@dataclass(frozen=True)
class PlantPoint:
    """Where the laws' defaults for a plant of one's own are designed, read from the plant (SI units).

    Parameters
    ----------
    state : tuple of float
        Nominal state: the plant's ``nominal_state``, else zeros (state units).
    payload : float
        Nominal payload: the plant's ``default_payload``, kg.
    payload_range : (float, float)
        The plant's ``payload_range``, else ``(payload, payload)``, kg.
    angle_range : (float, float) or None
        The plant's stated x1 box (``lower[0]``, ``upper[0]``), rad; None when it states none (or an infinite one).
    f0, g0 : float
        ``f`` and ``g`` at the nominal state and payload (units of x^(n), and of x^(n) per input unit).
    gain_sign : int
        The sign of ``g0``: +1 or -1.
    """

    state: tuple
    payload: float
    payload_range: tuple
    angle_range: tuple | None
    f0: float
    g0: float
    gain_sign: int

    def require_angle_range(self, law: str) -> tuple:
        """The stated x1 range, or ValueError naming ``law`` and what to declare."""
        if self.angle_range is None:
            raise ValueError(
                f"law {law!r} has no default for this plant: its fuzzy basis spans the plant's stated x1 range, and "
                "the plant states none; allowed: a plant with finite lower[0] and upper[0] (rad)"
            )
        return self.angle_range

    def require_order(self, law: str, order: int, plant_order: int) -> None:
        """ValueError naming ``law`` unless the plant is of the order the law's default is designed for."""
        if plant_order != order:
            raise ValueError(
                f"law {law!r} has no default for a plant of order {plant_order}: its default is designed for order "
                f"{order}; allowed: an instance of your own for this plant"
            )

    def input_scale(self, plant) -> float:
        """A quarter of the input span (input units) when both limits are finite, else ``max(1, 2 |f0 / g0|)``:
        the scale of the switching gains of the sliding-mode defaults."""
        lo, hi = float(plant.input_min), float(plant.input_max)
        if math.isfinite(lo) and math.isfinite(hi):
            return 0.25 * (hi - lo)
        return max(1.0, 2.0 * abs(self.f0 / self.g0))


def plant_point(plant, grid: int = 101) -> PlantPoint:
    """The nominal point of ``plant`` for the laws' defaults, checked against what every law assumes.

    Parameters
    ----------
    plant : plant object
        Its ``nominal_state`` (zeros if it has none), ``default_payload``, ``payload_range`` and state box.
    grid : int
        Points per range on which the sign of ``g`` is checked.

    Returns
    -------
    PlantPoint

    Raises
    ------
    ValueError
        When g is 0 or not finite at the nominal point (no control authority there), or changes sign over the
        stated x1 range and payload range (every law here divides by g or adapts it with one sign), naming where.
    """
    import numpy as np

    n = plant.order
    state = tuple(float(x) for x in (getattr(plant, "nominal_state", None) or (0.0,) * n))
    m = float(plant.default_payload)
    rng = getattr(plant, "payload_range", None)
    prange = (m, m) if rng is None else (float(rng[0]), float(rng[1]))
    lo, hi = plant.state_bounds()
    angles = (float(lo[0]), float(hi[0])) if math.isfinite(lo[0]) and math.isfinite(hi[0]) else None
    x = np.array(state)
    f0, g0 = float(plant.f(x, m)), float(plant.g(x, m))
    if not (math.isfinite(g0) and g0 != 0.0 and math.isfinite(f0)):
        raise ValueError(
            f"nominal_state={state!r} at payload {m!r} kg gives f = {f0!r}, g = {g0!r}; allowed: a nominal state "
            "where f is finite and g is finite and != 0 (control authority)"
        )
    sign = 1 if g0 > 0 else -1
    if angles is not None:
        inner = np.linspace(angles[0], angles[1], grid + 2)[1:-1]  # the open box: its edges may lack authority
        for mass in np.linspace(prange[0], prange[1], 5 if prange[1] > prange[0] else 1):
            for a in inner:
                x[0] = a
                g = float(plant.g(x, float(mass)))
                if not sign * g > 0:
                    raise ValueError(
                        f"g = {g!r} at x1 = {a:.4g} rad, payload {mass:.4g} kg has not the sign of g0 = {g0!r} at the "
                        "nominal state; allowed: a plant whose input gain keeps one sign over its stated x1 range "
                        "and payload range"
                    )
    return PlantPoint(state=state, payload=m, payload_range=prange, angle_range=angles, f0=f0, g0=g0, gain_sign=sign)


def paper_plants(
    arm: Callable[[Any], Any], servo: Callable[[Any], Any], other: Callable[[Any, PlantPoint], Any] | None = None
) -> Callable[[Any], Any]:
    """A ``default`` for :class:`LawSpec` that knows the paper's two plants, and derives the others' from the plant.

    Parameters
    ----------
    arm : callable
        ``arm(plant)``: the instance for a ``DelftArm`` (Section V-A, payload 0.35-1.8 kg).
    servo : callable
        ``servo(plant)``: the instance for a ``DCServo`` (Section V-B, 30 g).
    other : callable or None
        ``other(plant, point)``: the instance for any other plant (a user's :class:`~payloadctl.InputAffinePlant`),
        designed at ``point = plant_point(plant)``; it raises ValueError with the reason when the plant contradicts
        the law's assumptions. None: no default for other plants.

    Returns
    -------
    callable
        ``plant -> instance``; None for another plant when ``other`` is None.
    """

    def default(plant):
        if isinstance(plant, DCServo):
            return servo(plant)
        if isinstance(plant, DelftArm):
            return arm(plant)
        if other is None:
            return None
        return other(plant, plant_point(plant))

    return default
