"""Rigid loads attached to a link of a :class:`~payloadctl.arms.SerialArm` and detached again, exactly.

Attaching merges the load's mass, centre of mass and inertia into the link's (a rigid body of both); the arm
keeps the link's values from before in ``SerialArm.attached``, so that detaching restores them bit for bit
(no subtraction, which would leave rounding errors behind). Detaching one load of several gives the arm that
attaching the others in their order gives.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field

import numpy as np

from ._spatial import check_inertial, merge_inertial


@dataclass(frozen=True, eq=False)
class Payload:
    """A rigid load: mass, centre of mass in the frame of the link that holds it, and inertia about it.

    Parameters
    ----------
    mass : float
        kg (> 0).
    com : array_like, shape (3,)
        Centre of mass, m, in the URDF frame of the link that holds it (for a load at the tool point, start from
        ``SerialArm.tool_offset``, which is in the last link's frame).
    inertia : array_like, shape (3, 3), optional
        Inertia about the centre of mass, kg m^2, the link's axes (symmetric positive definite, or zero for a
        point mass, the default).
    link : int or str
        The link that holds it: an index ``0 .. n - 1`` (negative counts from the end; default -1, the last
        link) or a name of ``SerialArm.link_names``.
    name : str
        Name of the load, for :meth:`~payloadctl.arms.SerialArm.detach`.
    """

    mass: float
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = None  # type: ignore[assignment]  # None: a point mass, zeros after __post_init__
    link: int | str = -1
    name: str = "payload"

    def __post_init__(self) -> None:
        m = float(self.mass)
        if not (math.isfinite(m) and m > 0.0):
            raise ValueError(f"payload '{self.name}': mass={self.mass!r} is not allowed; allowed: a number > 0 kg")
        com = np.array(self.com, dtype=float)
        if com.shape != (3,) or not np.all(np.isfinite(com)):
            raise ValueError(f"payload '{self.name}': com={self.com!r} is not allowed; allowed: 3 finite numbers, m")
        inertia = np.zeros((3, 3)) if self.inertia is None else np.array(self.inertia, dtype=float)
        if inertia.shape != (3, 3):
            raise ValueError(f"payload '{self.name}': inertia has shape {inertia.shape}; allowed: (3, 3), kg m^2")
        check_inertial(f"payload '{self.name}'", m, inertia)
        for a in (com, inertia):
            a.setflags(write=False)
        object.__setattr__(self, "mass", m)
        object.__setattr__(self, "com", com)
        object.__setattr__(self, "inertia", inertia)


def link_index(arm, link) -> int:
    """Index of ``link`` (an index, negative from the end, or a link name) in ``arm``; ValueError naming it."""
    n = arm.dof
    if isinstance(link, str):
        if link not in arm.link_names:
            raise ValueError(f"link={link!r} is not a link of the arm; allowed: one of {list(arm.link_names)}")
        return arm.link_names.index(link)
    if isinstance(link, bool) or not isinstance(link, int | np.integer) or not -n <= int(link) < n:
        raise ValueError(f"link={link!r} is not allowed; allowed: an index in [{-n}, {n - 1}] or a link name")
    return int(link) % n


def _with_links(arm, mass, com, inertia, attached):
    """A copy of ``arm`` with the link arrays and the record of loads replaced (the other fields as they are)."""
    out = copy.copy(arm)
    for name, value in (("link_mass", mass), ("link_com", com), ("link_inertia", inertia)):
        value.setflags(write=False)
        object.__setattr__(out, name, value)
    object.__setattr__(out, "attached", attached)
    return out


def attach(arm, payload: Payload):
    """``arm`` with ``payload`` merged into its link (see :meth:`~payloadctl.arms.SerialArm.attach`)."""
    if not isinstance(payload, Payload):
        raise ValueError(f"payload={payload!r} is not allowed; allowed: a payloadctl.arms.Payload")
    if any(p.name == payload.name for p, _ in arm.attached):
        raise ValueError(f"payload name={payload.name!r} is already attached; allowed: a new name")
    i = link_index(arm, payload.link)
    mass, com, inertia = arm.link_mass.copy(), arm.link_com.copy(), arm.link_inertia.copy()
    before = (float(mass[i]), com[i].copy(), inertia[i].copy())
    m, c, j = merge_inertial(before[0], before[1], before[2], payload.mass, payload.com, payload.inertia)
    j = 0.5 * (j + j.T)
    check_inertial(f"link '{arm.link_names[i]}' with payload '{payload.name}'", m, j)
    mass[i], com[i], inertia[i] = m, c, j
    return _with_links(arm, mass, com, inertia, (*arm.attached, (payload, before)))


def detach(arm, name: str | None = None):
    """``arm`` without the load ``name`` (None: the last attached); see :meth:`~payloadctl.arms.SerialArm.detach`."""
    if not arm.attached:
        raise ValueError(f"detach(name={name!r}): the arm carries no attached payload; allowed: after attach()")
    names = [p.name for p, _ in arm.attached]
    if name is None:
        name = names[-1]
    if name not in names:
        raise ValueError(f"name={name!r} is not an attached payload; allowed: one of {names}")
    mass, com, inertia = arm.link_mass.copy(), arm.link_com.copy(), arm.link_inertia.copy()
    for p, (m, c, j) in reversed(arm.attached):  # back to the arm as it was before the first load, exactly
        i = link_index(arm, p.link)
        mass[i], com[i], inertia[i] = m, c, j
    out = _with_links(arm, mass, com, inertia, ())
    for p, _ in arm.attached:
        if p.name != name:
            out = attach(out, p)
    return out
