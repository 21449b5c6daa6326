"""Small rigid-body helpers in numpy (one state, for construction and inspection, not the kernels)."""

from __future__ import annotations

import math

import numpy as np


def rpy_matrix(rpy) -> np.ndarray:
    """Rotation matrix of URDF roll-pitch-yaw angles (rad), ``Rz(yaw) Ry(pitch) Rx(roll)``, shape (3, 3)."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def axis_angle(axis, angle: float) -> np.ndarray:
    """Rotation by ``angle`` (rad) about the unit vector ``axis`` (Rodrigues), shape (3, 3)."""
    k = np.asarray(axis, dtype=float)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * kx + (1.0 - np.cos(angle)) * (kx @ kx)


def z_to(axis) -> np.ndarray:
    """A rotation ``R`` with ``R @ e_z = axis`` (unit ``axis``), shape (3, 3): the kernels turn about z only."""
    a = np.asarray(axis, dtype=float)
    z = np.array([0.0, 0.0, 1.0])
    c = float(a @ z)
    if c > 1.0 - 1e-15:
        return np.eye(3)
    if c < -1.0 + 1e-15:
        return np.diag([1.0, -1.0, -1.0])  # half a turn about x
    v = np.cross(z, a)
    s = float(np.linalg.norm(v))
    return axis_angle(v / s, float(np.arctan2(s, c)))


def point_inertia(mass: float, offset) -> np.ndarray:
    """Inertia (kg m^2) of a point ``mass`` (kg) at ``offset`` (m) about the origin, shape (3, 3)."""
    r = np.asarray(offset, dtype=float)
    return mass * (float(r @ r) * np.eye(3) - np.outer(r, r))


def merge_inertial(m1, c1, i1, m2, c2, i2) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (kg), centre of mass (m) and inertia about it (kg m^2) of two bodies rigidly joined (same frame)."""
    m = m1 + m2
    c = (m1 * np.asarray(c1) + m2 * np.asarray(c2)) / m if m > 0.0 else np.zeros(3)
    inertia = i1 + point_inertia(m1, np.asarray(c1) - c) + i2 + point_inertia(m2, np.asarray(c2) - c)
    return m, c, inertia


def check_inertial(where: str, mass: float, inertia) -> None:
    """Raise ``ValueError`` naming ``where`` for a negative mass or an inertia that is not symmetric positive
    definite (the zero matrix is allowed: a massless frame or a point mass)."""
    if not (math.isfinite(mass) and mass >= 0.0):
        raise ValueError(f"{where}: mass={mass!r} is not allowed; allowed: a finite number >= 0 kg")
    i = np.asarray(inertia, dtype=float)
    if not np.all(np.isfinite(i)) or not np.allclose(i, i.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(i).max())):
        raise ValueError(f"{where}: inertia={i.tolist()!r} is not allowed; allowed: a finite symmetric 3x3 matrix")
    if np.any(i != 0.0):
        low = float(np.linalg.eigvalsh(i).min())
        if not low > 0.0:
            raise ValueError(
                f"{where}: inertia={i.tolist()!r} has eigenvalue {low:.3g} kg m^2; "
                "allowed: a positive definite matrix (or all zeros)"
            )
