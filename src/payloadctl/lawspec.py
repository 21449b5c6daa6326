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

STRUCTURES = ("decentralised", "computed_torque", "gravity_compensation")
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
        ``computed_torque`` (outputs are accelerations, rad/s^2) or ``gravity_compensation`` (torque plus g(q, m)).
    nominal_model : bool
        The structure's arm model takes the case's nominal payload (True) or the true one, an oracle (False);
        unused by ``decentralised``.
    space : mapping of str to Range
        Default search space of the arm controller's design knobs (``bandwidth``, ...).
    """

    joint_laws: Callable[..., tuple]
    structure: str = "decentralised"
    nominal_model: bool = False
    space: Mapping[str, Range] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if not callable(self.joint_laws):
            raise ValueError(f"joint_laws={self.joint_laws!r} is not allowed; allowed: a callable")
        if self.structure not in STRUCTURES:
            raise ValueError(f"structure={self.structure!r} is not allowed; allowed: {', '.join(STRUCTURES)}")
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
    """

    name: str
    cls: type
    default: Callable[[Any], Any] | None
    space: Mapping[str, Range] = field(default_factory=dict)
    arm: ArmUse | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not _NAME.match(self.name):
            raise ValueError(f"name={self.name!r} is not allowed; allowed: lower case, digits and _, e.g. 'pid'")
        if not isinstance(self.cls, type):
            raise ValueError(f"law {self.name!r}: cls={self.cls!r} is not allowed; allowed: a class")
        if self.default is not None and not callable(self.default):
            raise ValueError(f"law {self.name!r}: default={self.default!r} is not allowed; allowed: a callable")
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


def paper_plants(arm: Callable[[Any], Any], servo: Callable[[Any], Any]) -> Callable[[Any], Any]:
    """A ``default`` for :class:`LawSpec` that knows the paper's two plants.

    Parameters
    ----------
    arm : callable
        ``arm(plant)``: the instance for a ``DelftArm`` (Section V-A, payload 0.35-1.8 kg).
    servo : callable
        ``servo(plant)``: the instance for a ``DCServo`` (Section V-B, 30 g).

    Returns
    -------
    callable
        ``plant -> instance``, None for any other plant.
    """

    def default(plant):
        if isinstance(plant, DCServo):
            return servo(plant)
        if isinstance(plant, DelftArm):
            return arm(plant)
        return None

    return default
