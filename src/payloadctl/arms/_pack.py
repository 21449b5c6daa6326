"""Packing a :class:`SerialArm` into the kernels' parameter vector, in frames of the modified Denavit-Hartenberg
convention (Craig): each fixed transform between joints is then ``Rx(alpha) Rz(theta)`` and a translation,
which costs the kernels half the operations of a general rotation."""

from __future__ import annotations

import math

import numpy as np

from ._spatial import point_inertia

_EPS = 1e-12


def _perpendicular(z: np.ndarray) -> np.ndarray:
    """A unit vector perpendicular to the unit vector ``z``."""
    e = np.eye(3)[int(np.argmin(np.abs(z)))]
    x = e - (e @ z) * z
    return x / np.linalg.norm(x)


def kernel_frames(axes: np.ndarray, origins: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """Frames ``(rotation, origin)`` in the base at q = 0, one per joint: z along the joint's axis line (through
    ``origins[i]`` along ``axes[i]``), origin and x along the common normal to the next joint's axis.

    Any such frame moves with its link (a rotation about, or a shift along, a joint's own axis commutes with the
    joint's motion); with these, frame ``i - 1``'s x is perpendicular to joint ``i``'s axis, so the fixed rotation
    between them is ``Rx(alpha) Rz(theta)``.
    """
    n = axes.shape[0]
    frames: list[tuple[np.ndarray, np.ndarray]] = []
    for i in range(n):
        z, o = axes[i], origins[i]
        if i == n - 1:
            x = frames[-1][0][:, 0] if frames else _perpendicular(z)
            x = x - (x @ z) * z
            x = x / np.linalg.norm(x) if np.linalg.norm(x) > _EPS else _perpendicular(z)
        else:
            z2, o2 = axes[i + 1], origins[i + 1]
            w = np.cross(z, z2)
            if np.linalg.norm(w) > 1e-9:  # skew or intersecting axes: the unique common normal
                t = float(np.cross(o2 - o, z2) @ w) / float(w @ w)
                o = o + t * z
                x = w / np.linalg.norm(w)
            else:  # parallel axes: the normal through this joint's origin
                d = (o2 - o) - float((o2 - o) @ z) * z
                x = d / np.linalg.norm(d) if np.linalg.norm(d) > 1e-9 else _perpendicular(z)
        frames.append((np.column_stack([x, np.cross(z, x), z]), o))
    return frames


def pack(arm, head: int, block: int) -> np.ndarray:
    """The parameter vector of ``arm`` (a :class:`SerialArm`), laid out as ``_kernels`` documents."""
    n = arm.dof
    poses = arm.link_poses(np.zeros(n))
    axes = np.array([rot @ a for (rot, _), a in zip(poses, arm.joint_axis, strict=True)])
    frames = kernel_frames(axes, np.array([o for _, o in poses]))
    p = np.empty(head + block * n)
    p[0] = n
    p[1:4] = frames[0][0].T @ arm.gravity  # the base frame: frame 0 at q = 0
    prev_rot, prev_org = frames[0]
    for i in range(n):
        (k_rot, k_org), (u_rot, u_org) = frames[i], poses[i]
        rel_rot, rel_pos = prev_rot.T @ k_rot, prev_rot.T @ (k_org - prev_org)
        if abs(rel_rot[0, 2]) > 1e-9:  # pragma: no cover - kernel_frames guarantees it
            raise AssertionError(f"joint {i}: frames are not Denavit-Hartenberg ({rel_rot[0, 2]})")
        alpha = math.atan2(-rel_rot[1, 2], rel_rot[2, 2])
        theta = math.atan2(-rel_rot[0, 1], rel_rot[0, 0])
        q_rot, q_pos = u_rot.T @ k_rot, u_rot.T @ (k_org - u_org)  # kernel frame in the link's frame
        mass = float(arm.link_mass[i])
        com = q_rot.T @ (arm.link_com[i] - q_pos)
        inertia = q_rot.T @ arm.link_inertia[i] @ q_rot + point_inertia(mass, com)  # about the frame's origin
        b = head + block * i
        p[b : b + 3] = math.cos(alpha), math.sin(alpha), theta
        p[b + 3 : b + 6] = rel_pos
        p[b + 6] = mass
        p[b + 7 : b + 10] = mass * com
        p[b + 10 : b + 16] = inertia[[0, 1, 2, 0, 0, 1], [0, 1, 2, 1, 2, 2]]  # xx, yy, zz, xy, xz, yz
        p[b + 16] = arm.damping[i]
        if i == n - 1:
            p[4:7] = q_rot.T @ (arm.tool_offset - q_pos)
        prev_rot, prev_org = k_rot, k_org
    return p
