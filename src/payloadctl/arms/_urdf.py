"""A reader of the URDF subset that describes a fixed-base serial arm (``xml.etree``; no meshes, no network).

Read: ``<link>`` with ``<inertial>`` (``origin xyz rpy``, ``mass value``, ``inertia ixx ixy ixz iyy iyz izz``);
``<joint>`` of type ``revolute``, ``continuous``, ``prismatic`` or ``fixed`` with ``origin``, ``axis`` (default
``1 0 0``), ``parent``, ``child``, ``limit lower upper effort`` and ``dynamics damping``. Fixed joints are folded
in: their child's inertia joins the moving link it is fixed to, and their transform joins the next joint's.
Ignored: ``visual``, ``collision``, ``transmission``, ``gazebo``, ``mimic``, ``velocity`` limits, ``friction``
and any other tag. The links carried by the base (the root and links fixed to it) do not move and do not enter
the dynamics.

Torque limits: ``effort`` is the joint's torque limit (N m); ``effort="0"``, a ``<limit>`` without ``effort``
and a joint without ``<limit>`` mean no limit (``inf``). A revolute joint without ``<limit>`` has no position
limits either, and a missing ``lower`` or ``upper`` leaves that side unbounded, as ``lower`` equal to ``upper``
does both (exporters write ``lower="0" upper="0"`` when no limit is given; URDF's default of 0 on both sides
would leave the joint no motion).

Locked joints (as Pinocchio's ``buildReducedModel``): a movable joint named in ``lock`` (a revolute, continuous
or prismatic one) is held at the given position (rad or m) and folded in as a fixed joint at that pose; with
``lock_beyond_tool=True`` so is every movable joint that is not between the base and ``tool_link`` (a gripper's
fingers, at ``lock``'s value or 0), and the rigid remainder joins the link it rides on. The chain's joints must
be revolute or continuous.
"""

from __future__ import annotations

import os
import xml.etree.ElementTree as ET

import numpy as np

from ._spatial import axis_angle, check_inertial, merge_inertial, rpy_matrix

_TYPES = ("revolute", "continuous", "prismatic", "fixed")
_MOVING = ("revolute", "continuous")


def _floats(where: str, element, attr: str, count: int, default: str | None = None) -> np.ndarray:
    text = element.get(attr, default) if element is not None else default
    if text is None:
        raise ValueError(f"{where}: attribute {attr!r} is missing; allowed: {count} numbers")
    try:
        a = np.array([float(t) for t in text.split()])
    except ValueError:
        raise ValueError(f"{where}: {attr}={text!r} is not allowed; allowed: {count} numbers") from None
    if a.shape != (count,) or not np.all(np.isfinite(a)):
        raise ValueError(f"{where}: {attr}={text!r} is not allowed; allowed: {count} finite numbers")
    return a


def _origin(where: str, element) -> tuple[np.ndarray, np.ndarray]:
    o = element.find("origin")
    return rpy_matrix(_floats(where, o, "rpy", 3, "0 0 0")), _floats(where, o, "xyz", 3, "0 0 0")


def _inertial(name: str, link) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (kg), centre of mass (m) and inertia about it (kg m^2) of one link, in the link's frame."""
    where = f"link '{name}'"
    el = link.find("inertial")
    if el is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    rot, com = _origin(where, el)
    mass = float(_floats(where, el.find("mass"), "value", 1)[0])
    i = el.find("inertia")
    if i is None:
        raise ValueError(f"{where}: <inertial> has no <inertia>; allowed: ixx ixy ixz iyy iyz izz")
    xx, xy, xz, yy, yz, zz = (float(_floats(where, i, a, 1)[0]) for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    inertia = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    check_inertial(where, mass, inertia)
    return mass, com, rot @ inertia @ rot.T


def _limits(where: str, el, kind: str) -> tuple[float, float, float]:
    """Position limits (rad or m) and torque limit (N m; inf for none) of a movable joint."""
    limit = el.find("limit")
    bounded = kind != "continuous" and limit is not None
    has = {a: bounded and limit.get(a) is not None for a in ("lower", "upper")}
    lo = float(_floats(where, limit, "lower", 1)[0]) if has["lower"] else -np.inf
    hi = float(_floats(where, limit, "upper", 1)[0]) if has["upper"] else np.inf
    if lo == hi:  # exporters write lower="0" upper="0" for a joint without limits: a joint cannot be held still
        lo, hi = -np.inf, np.inf
    effort = float(_floats(where, limit, "effort", 1, "0")[0]) if limit is not None else 0.0
    if effort < 0.0:
        raise ValueError(f"{where}: effort={effort!r} is not allowed; allowed: a number >= 0 N m (0: no limit)")
    return lo, hi, (effort if effort > 0.0 else np.inf)


def _motion(where: str, el, kind: str, value: float) -> tuple[np.ndarray, np.ndarray]:
    """Rotation and translation of a movable joint held at ``value`` (rad or m), in its own frame."""
    axis = _floats(where, el.find("axis"), "xyz", 3, "1 0 0")
    norm = float(np.linalg.norm(axis))
    if not norm > 0.0:
        raise ValueError(f"{where}: axis={axis.tolist()!r} is not allowed; allowed: a non-zero vector")
    axis = axis / norm
    if kind == "prismatic":
        return np.eye(3), axis * value
    return axis_angle(axis, value), np.zeros(3)


def _locked(joints: dict, lock, lock_beyond_tool: bool, tool_link, parent_joint: dict) -> dict[str, float]:
    """The positions of the joints to fold in as fixed ones, checked."""
    out: dict[str, float] = {}
    for name, value in dict(lock or {}).items():
        if name not in joints:
            raise ValueError(f"lock names joint {name!r}, which is not in the URDF; allowed: one of {sorted(joints)}")
        el, kind, _, _ = joints[name]
        if kind == "fixed":
            raise ValueError(f"lock names joint {name!r}, which is fixed; allowed: a movable joint")
        x = float(value)
        lo, hi, _ = _limits(f"joint '{name}'", el, kind)
        if not (np.isfinite(x) and lo <= x <= hi):
            raise ValueError(f"lock[{name!r}]={value!r} is not allowed; allowed: a number in [{lo}, {hi}]")
        out[name] = x
    if lock_beyond_tool:
        if tool_link is None:
            raise ValueError("lock_beyond_tool=True is not allowed without tool_link; allowed: a tool_link")
        path, link = set(), tool_link
        while link in parent_joint:
            path.add(parent_joint[link])
            link = joints[parent_joint[link]][2]
        for name, (_, kind, _, _) in joints.items():
            if kind != "fixed" and name not in path:
                out.setdefault(name, 0.0)
    return out


def urdf_fields(
    path, tool_offset=(0.0, 0.0, 0.0), tool_link: str | None = None, gravity=(0.0, 0.0, -9.81), lock=None,
    lock_beyond_tool: bool = False,
) -> dict:  # fmt: skip
    """The :class:`~payloadctl.arms.SerialArm` fields of the URDF file ``path`` (``payloadctl.arms.read_urdf``
    builds the arm from them; the arguments and the errors are its own)."""
    try:
        root = ET.parse(os.fspath(path)).getroot()
    except ET.ParseError as exc:
        raise ValueError(f"path={os.fspath(path)!r} is not well-formed XML ({exc}); allowed: a URDF file") from None
    if root.tag != "robot":
        raise ValueError(f"path={os.fspath(path)!r} has root <{root.tag}>; allowed: a URDF file with root <robot>")
    links = {}
    for el in root.findall("link"):
        name = el.get("name")
        if not name:
            raise ValueError("a <link> has no name; allowed: <link name=...>")
        links[name] = _inertial(name, el)
    joints: dict[str, tuple] = {}
    parent_joint: dict[str, str] = {}
    for el in root.findall("joint"):
        name = el.get("name") or "?"
        where = f"joint '{name}'"
        kind = el.get("type")
        if kind not in _TYPES:
            raise ValueError(f"{where}: type={kind!r} is not allowed; allowed: {', '.join(map(repr, _TYPES))}")
        ends = []
        for tag in ("parent", "child"):
            e = el.find(tag)
            link = e.get("link") if e is not None else None
            if link not in links:
                raise ValueError(f"{where}: {tag} link={link!r} is not defined; allowed: one of {sorted(links)}")
            ends.append(link)
        if ends[1] in parent_joint:
            raise ValueError(f"{where}: link '{ends[1]}' is already the child of joint '{parent_joint[ends[1]]}'")
        parent_joint[ends[1]] = name
        joints[name] = (el, kind, ends[0], ends[1])
    roots = [name for name in links if name not in parent_joint]
    if len(roots) != 1:
        shown = roots[1:] if roots else sorted(links)
        raise ValueError(f"link '{shown[0]}' is not attached to the chain by any joint (a missing joint?)")
    if tool_link is not None and tool_link not in links:
        raise ValueError(f"tool_link={tool_link!r} is not a link of the URDF; allowed: one of {sorted(links)}")
    locked = _locked(joints, lock, lock_beyond_tool, tool_link, parent_joint)
    children: dict[str, list[str]] = {}
    for name, (_, _, parent, _) in joints.items():
        children.setdefault(parent, []).append(name)

    # walk from the root: every link rides on a body (-1: the base) at a fixed transform
    body = {roots[0]: (-1, np.eye(3), np.zeros(3))}
    moving: list[dict] = []
    stack = [roots[0]]
    while stack:
        link = stack.pop()
        b, rot, pos = body[link]
        for jname in children.get(link, []):
            el, kind, _, child = joints[jname]
            where = f"joint '{jname}'"
            r_o, p_o = _origin(where, el)
            r_j, p_j = rot @ r_o, pos + rot @ p_o
            if kind == "fixed" or jname in locked:
                if jname in locked:
                    r_m, p_m = _motion(where, el, kind, locked[jname])
                    r_j, p_j = r_j @ r_m, p_j + r_j @ p_m
                body[child] = (b, r_j, p_j)
            else:
                if kind not in _MOVING:
                    raise ValueError(
                        f"{where}: type={kind!r} is not allowed in the chain; allowed: 'revolute', 'continuous', "
                        "or the joint held by lock= (or lock_beyond_tool=True beyond the tool link)"
                    )
                if b != len(moving) - 1:
                    raise ValueError(
                        f"{where}: it branches the chain at link '{link}'; allowed: a serial chain (or a tool_link "
                        "with lock_beyond_tool=True, or lock= for the other branch's joints)"
                    )
                axis = _floats(where, el.find("axis"), "xyz", 3, "1 0 0")
                lo, hi, effort = _limits(where, el, kind)
                damping = float(_floats(where, el.find("dynamics"), "damping", 1, "0")[0])
                moving.append(
                    dict(name=jname, link=child, rpy=r_j, xyz=p_j, axis=axis, lo=lo, hi=hi, effort=effort,
                         damping=damping, mass=0.0, com=np.zeros(3), inertia=np.zeros((3, 3)))
                )  # fmt: skip
                body[child] = (len(moving) - 1, np.eye(3), np.zeros(3))
            stack.append(child)
    if not moving:
        raise ValueError(
            f"path={os.fspath(path)!r} has no revolute or continuous joint (not locked); allowed: n >= 1 joints"
        )
    for link, (b, rot, pos) in body.items():
        if b >= 0:
            mass, com, inertia = links[link]
            j = moving[b]
            j["mass"], j["com"], j["inertia"] = merge_inertial(
                j["mass"], j["com"], j["inertia"], mass, pos + rot @ com, rot @ inertia @ rot.T
            )
    if tool_link is None:
        t_rot, t_pos = np.eye(3), np.zeros(3)
    else:
        b, t_rot, t_pos = body[tool_link]
        if b != len(moving) - 1:
            raise ValueError(
                f"tool_link={tool_link!r} does not ride on the last moving link; allowed: "
                f"'{moving[-1]['link']}' or a link fixed to it"
            )
    offset = t_pos + t_rot @ np.asarray(tool_offset, dtype=float).reshape(3)
    return dict(
        joint_xyz=np.array([j["xyz"] for j in moving]),
        joint_rpy=np.array([_rpy(j["rpy"]) for j in moving]),
        joint_axis=np.array([j["axis"] for j in moving]),
        link_mass=np.array([j["mass"] for j in moving]),
        link_com=np.array([j["com"] for j in moving]),
        link_inertia=np.array([j["inertia"] for j in moving]),
        damping=np.array([j["damping"] for j in moving]),
        torque_limit=np.array([j["effort"] for j in moving]),
        position_lower=np.array([j["lo"] for j in moving]),
        position_upper=np.array([j["hi"] for j in moving]),
        gravity=np.asarray(gravity, dtype=float),
        tool_offset=offset,
        joint_names=tuple(j["name"] for j in moving),
        link_names=tuple(j["link"] for j in moving),
        name=root.get("name", "arm"),
    )


def _rpy(rot: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw (rad) of a rotation matrix, the inverse of :func:`rpy_matrix`."""
    pitch = np.arcsin(-np.clip(rot[2, 0], -1.0, 1.0))
    if abs(rot[2, 0]) < 1.0 - 1e-12:
        return np.array([np.arctan2(rot[2, 1], rot[2, 2]), pitch, np.arctan2(rot[1, 0], rot[0, 0])])
    return np.array([np.arctan2(-rot[1, 2], rot[1, 1]), pitch, 0.0])  # gimbal lock: roll and yaw are one angle
