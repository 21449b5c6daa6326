"""What a device says it is (its DESCRIPTION frame), and the host's check against the scenario before a run.

A version-2 device answers a DESCRIBE with a DESCRIPTION (:mod:`~payloadctl.realtime.protocol`): the plant kind,
the input unit and limits, the number of joints and the sample rates it accepts. Before the first COMMAND the
host compares it with the scenario's plant and the requested rate (:func:`check`):

=============  ===========================================================================================
item           accepted when
=============  ===========================================================================================
plant kind     the device's kind code is the plant's (:data:`KINDS`, the codes of :mod:`payloadctl.plants`)
input unit     the device's unit code is the plant's (:data:`UNITS`; ``plant_unit``)
input limits   the plant's [input_min, input_max] lies within the device's, in the same unit (a scenario may
               narrow them, never widen them)
joints         equal
sample rate    rate_min <= rate <= rate_max of the device
=============  ===========================================================================================

Any difference is a :class:`DeviceMismatch` (a ``ValueError``) naming every item that differs, what the device
says and what the scenario needs; the device has then received a DESCRIBE and nothing else. A device that gives
no description (a version-1 device) is refused the same way unless the caller states what it is
(``assumed``: ``--assume-device KIND``).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable
from typing import NamedTuple

from ..plants import ARM, ARM_FULL, GENERIC, SERVO
from .protocol import VERSION

OTHER = 0xFFFF
"""Kind code of a device that is none of the plants of :mod:`payloadctl.plants`."""

KINDS = {ARM: "delft-arm", ARM_FULL: "delft-arm-full", SERVO: "dc-servo", GENERIC: "input-affine", OTHER: "other"}
"""Plant kind code on the wire -> name (the codes are the plants' own ``kind``)."""

UNSPECIFIED, METRE, VOLT, AMPERE, NEWTON_METRE, NEWTON, RADIAN = range(7)
UNITS = {UNSPECIFIED: "unspecified", METRE: "m", VOLT: "V", AMPERE: "A", NEWTON_METRE: "N m", NEWTON: "N",
         RADIAN: "rad"}  # fmt: skip
"""Input unit code on the wire -> SI symbol."""

KIND_UNITS = {ARM: METRE, ARM_FULL: METRE, SERVO: VOLT, GENERIC: UNSPECIFIED}
"""The input unit of each plant kind (the Delft arm's spring set distance, the servo's armature voltage)."""

_UNIT_NAMES = {"metre": METRE, "meter": METRE, "volt": VOLT, "ampere": AMPERE, "newton-metre": NEWTON_METRE,
               "newton": NEWTON, "radian": RADIAN}  # fmt: skip


class DeviceMismatch(ValueError):
    """A device that does not match the scenario (or gives no description): one line, for the CLI.

    ``differences`` lists one phrase per item that differs (empty for a device without a description).
    """

    def __init__(self, message: str, differences: Iterable[str] = ()) -> None:
        super().__init__(message)
        self.differences = tuple(differences)


class DeviceWarning(UserWarning):
    """The host proceeds with a description it was told (``--assume-device``), not one the device sent."""


class DeviceDescription(NamedTuple):
    """The payload of a DESCRIPTION frame, in wire order.

    Parameters
    ----------
    kind : int
        Plant kind code (:data:`KINDS`).
    unit : int
        Input unit code (:data:`UNITS`).
    joints : int
        Number of joints.
    name : str
        ASCII name, at most 16 bytes (informative).
    input_min, input_max : float
        Input limits, in the input unit (SI).
    rate_min, rate_max : float
        Sample rates the device accepts, Hz.
    """

    kind: int
    unit: int
    joints: int
    name: str
    input_min: float
    input_max: float
    rate_min: float
    rate_max: float

    def wire(self) -> tuple:
        """The values to :func:`~payloadctl.realtime.protocol.encode` a DESCRIPTION with (the name as bytes)."""
        name = self.name.encode("ascii", "replace")[:16]
        return (self.kind, self.unit, self.joints, name, *map(float, self[4:]))

    @classmethod
    def from_frame(cls, frame) -> DeviceDescription:
        """The description in a decoded DESCRIPTION frame (any bytes of the name are read, as ASCII or ``?``)."""
        kind, unit, joints, name, *floats = frame.values
        text = bytes(name).rstrip(b"\0").decode("ascii", "replace")
        return cls(kind, unit, joints, "".join(c if c.isascii() and c.isprintable() else "?" for c in text), *floats)

    def summary(self) -> str:
        """One phrase: kind (name), input limits and unit, joints and rates."""
        who = kind_name(self.kind) + (f" ({self.name})" if self.name else "")
        return (f"{who}, input [{self.input_min:g}, {self.input_max:g}] {unit_name(self.unit)}, "
                f"{self.joints} joint(s), {self.rate_min:g} to {self.rate_max:g} Hz")  # fmt: skip


def kind_name(code: int) -> str:
    """The name of a plant kind code (``code N (unknown)`` for one not in :data:`KINDS`)."""
    return KINDS.get(code, f"code {code} (unknown)")


def unit_name(code: int) -> str:
    """The symbol of an input unit code (``code N (unknown)`` for one not in :data:`UNITS`)."""
    return UNITS.get(code, f"code {code} (unknown)")


def kind_code(name, parameter: str = "assume") -> int:
    """The code of a plant kind given by name (:data:`KINDS`); raises ValueError naming ``parameter``, the value
    and the names allowed."""
    for code, text in KINDS.items():
        if name == text and code != OTHER:
            return code
    allowed = ", ".join(t for c, t in KINDS.items() if c != OTHER)
    raise ValueError(f"{parameter}={name!r} is not allowed; allowed: one of {allowed}")


def plant_unit(plant) -> int:
    """The input unit code of ``plant``: its ``input_unit`` (a symbol or name of :data:`UNITS`) if it states one,
    else the unit of its kind (:data:`KIND_UNITS`)."""
    unit = getattr(plant, "input_unit", None)
    if unit:  # None or "" (a plant that states no unit): the unit of its kind
        for code, symbol in UNITS.items():
            if unit == symbol:
                return code
        if unit in _UNIT_NAMES:
            return _UNIT_NAMES[unit]
        raise ValueError(f"input_unit={unit!r} is not allowed; allowed: one of {', '.join(UNITS.values())}")
    return KIND_UNITS.get(plant.kind, UNSPECIFIED)


def plant_joints(plant) -> int:
    """The number of joints of ``plant`` (its ``joints``; 1 for the single-joint plants of :mod:`payloadctl.plants`)."""
    return int(getattr(plant, "joints", 1))


def describe_plant(plant, rate_range: tuple[float, float], name: str | None = None) -> DeviceDescription:
    """The description of a device that serves ``plant`` (what ``servo-sim`` sends).

    Parameters
    ----------
    plant : plant object
        Its ``kind``, ``input_min`` and ``input_max`` (input unit, SI) and ``plant_unit`` are sent.
    rate_range : tuple of float
        Lowest and highest sample rate the device accepts, Hz.
    name : str or None
        ASCII name, at most 16 bytes (default the plant's class name).

    Returns
    -------
    DeviceDescription
    """
    kind = int(plant.kind) if plant.kind in KINDS else OTHER
    lo, hi = rate_range
    text = type(plant).__name__ if name is None else name
    return DeviceDescription(kind, plant_unit(plant), plant_joints(plant), text[:16], float(plant.input_min),
                             float(plant.input_max), float(lo), float(hi))  # fmt: skip


def assumed(kind: str, plant) -> DeviceDescription:
    """The description of a device without DESCRIBE, as the user states it: ``kind`` by name (``dc-servo``), its
    unit (:data:`KIND_UNITS`; the plant's for ``input-affine``), the plant's limits and joints, any rate.

    Parameters
    ----------
    kind : str
        A name of :data:`KINDS` (``--assume-device``).
    plant : plant object
        The scenario's plant.

    Returns
    -------
    DeviceDescription
        Named ``assumed``; :func:`check` then compares the stated kind and unit with the plant's.
    """
    code = kind_code(kind)
    unit = plant_unit(plant) if code == GENERIC else KIND_UNITS[code]
    return DeviceDescription(code, unit, plant_joints(plant), "assumed", float(plant.input_min),
                             float(plant.input_max), 0.0, math.inf)  # fmt: skip


def _le(a: float, b: float) -> bool:
    """a <= b, up to rounding (1e-9 relative); False when either is NaN."""
    return a <= b or math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12)


def differences(description: DeviceDescription, plant, rate: float, needs: str = "scenario needs") -> list[str]:
    """One phrase per item of the module table on which ``description`` and (``plant``, ``rate`` Hz) differ."""
    d = description
    out = []
    if d.kind != plant.kind:
        who = kind_name(d.kind) + (f" ({d.name})" if d.name else "")
        out.append(f"plant kind: device says {who}, {needs} {kind_name(plant.kind)}")
    unit = plant_unit(plant)
    if d.unit != unit:
        out.append(f"input unit: device says {unit_name(d.unit)}, {needs} {unit_name(unit)}")
    lo, hi = float(plant.input_min), float(plant.input_max)
    if d.unit != unit or not (_le(d.input_min, lo) and _le(hi, d.input_max)):  # other units: not comparable
        within = " (within the device's)" if d.unit == unit else ""
        out.append(
            f"input limits: device says [{d.input_min:g}, {d.input_max:g}] {unit_name(d.unit)}, {needs} "
            f"[{lo:g}, {hi:g}] {unit_name(unit)}{within}"
        )
    joints = plant_joints(plant)
    if d.joints != joints:
        out.append(f"joints: device says {d.joints}, {needs} {joints}")
    if not (_le(d.rate_min, rate) and _le(rate, d.rate_max)):
        out.append(f"sample rate: device says {d.rate_min:g} to {d.rate_max:g} Hz, the run needs rate={rate:g} Hz")
    return out


def check(description: DeviceDescription, plant, rate: float, device: str = "the device",
          scenario: str = "the scenario") -> None:  # fmt: skip
    """Refuse a device that does not match: raise :class:`DeviceMismatch` naming every difference.

    Parameters
    ----------
    description : DeviceDescription
        What the device says (or what it was assumed to be).
    plant : plant object
        The scenario's plant.
    rate : float
        The requested sample rate, Hz.
    device : str
        How the message names the device (its address).
    scenario : str
        How the message names the scenario.

    Raises
    ------
    DeviceMismatch
        One line: ``device X does not match scenario Y: plant kind: device says ..., scenario needs ...; ...``.
    """
    found = differences(description, plant, rate)
    if found:
        raise DeviceMismatch(
            f"{device} does not match {scenario}: {'; '.join(found)}; refused before any COMMAND", found
        )


def accept(description: DeviceDescription | None, version: int, device: str, plant, rate: float, scenario: str,
           assume: str | None = None, report=None) -> tuple[DeviceDescription, bool]:  # fmt: skip
    """The description to run with: the device's, checked; or, for a device without one, the one ``assume`` states.

    Parameters
    ----------
    description : DeviceDescription or None
        What the device sent (None: it answered no DESCRIBE).
    version : int
        The wire-format version it speaks.
    device : str
        How messages name the device (``device udp://...``).
    plant : plant object
        The scenario's plant.
    rate : float
        The requested sample rate, Hz.
    scenario : str
        How messages name the scenario.
    assume : str or None
        The kind a device without DESCRIBE is stated to be (``--assume-device``), or None to refuse it.
    report : callable or None
        ``report(line)`` for the one line saying an assumed description is used (default: a
        :class:`DeviceWarning`).

    Returns
    -------
    tuple
        ``(description, assumed)``: the description checked, and whether it was assumed.

    Raises
    ------
    DeviceMismatch
        The device does not match, or gives no description and ``assume`` is None.
    """
    if description is not None:
        check(description, plant, rate, device, scenario)
        return description, False
    how = f"speaks wire-format version {version}" if version != VERSION else "answers no DESCRIBE"
    if assume is None:
        kinds = ", ".join(t for c, t in KINDS.items() if c != OTHER)
        raise DeviceMismatch(
            f"{device} {how}, so it cannot say what it is; allowed: a device of version {VERSION} (DESCRIBE), or "
            f"--assume-device KIND (open_device(..., assume=KIND)) to state it, KIND one of {kinds}"
        )
    d = assumed(assume, plant)
    check(d, plant, rate, f"{device} (assumed {assume})", scenario)
    line = (f"{device} {how}: assuming it is a {assume} with input [{d.input_min:g}, {d.input_max:g}] "
            f"{unit_name(d.unit)} as --assume-device says; its plant, limits and rates are not checked")  # fmt: skip
    if report is not None:
        report(line)
    else:
        warnings.warn(line, DeviceWarning, stacklevel=4)
    return d, True
