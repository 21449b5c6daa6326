"""The arm's dynamics linear in inertial parameters: ``tau = Y(q, dq, ddq) pi`` (the regressor).

A body's 10 inertial parameters ``pi``, in the order of Pinocchio's ``Inertia.toDynamicParameters``:

``pi = (m, m c_x, m c_y, m c_z, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``

mass (kg), first moment (kg m, ``c`` the centre of mass in the body's frame) and the inertia about the frame's
origin (kg m^2, the frame's axes). :func:`inertial_parameters` and :func:`inertial_from_parameters` convert
from and to a mass, a centre of mass and an inertia about it.

Two regressors, both from the numba kernels of :mod:`._regressor` (one state here; ``*_lanes`` for batches):

- the payload regressor (n x 10): ``pi`` of a load rigidly held by the last link, in the tool frame (origin at
  ``SerialArm.tool_offset``, the axes of the last link's URDF frame); ``Y pi`` is the torque the load adds;
- the full regressor (n x 10 n): block ``j`` multiplies link ``j``'s parameters in its URDF frame (origin at
  joint ``j``, as Pinocchio's ``computeJointTorqueRegressor``); ``Y pi`` is the inverse dynamics without friction.

At a reference motion (the adaptive computed torque of Slotine and Li, :mod:`payloadctl.controllers.adaptive_ct`),
from the kernels of :mod:`._slotine_li`: :func:`reference_dynamics` ``M(q) a + C(q, dq) v + g(q)`` and
:func:`reference_payload_regressor` ``Y_p(q, dq, v, a)``, with ``C`` the Christoffel factorisation.
"""

from __future__ import annotations

import weakref

import numpy as np

from ._kernels import arm_inverse_dynamics_lanes, scratch_size
from ._pack import kernel_frames
from ._regressor import arm_payload_regressor_lanes, arm_regressor_lanes, regressor_scratch_size
from ._slotine_li import (
    arm_reference_dynamics_lanes,
    arm_reference_payload_regressor_lanes,
    reference_dynamics_scratch_size,
    reference_regressor_scratch_size,
)


def regressor_targets(arm) -> np.ndarray:
    """The frames of the parameters for the regressor kernels, shape (12 (n + 1),): for each link then for the
    tool, the rotation (row-major 3 x 3) from the kernel's frame into the URDF link's axes and the origin (m) of
    the URDF link frame (the tool point for the tool) in the kernel's frame.

    Parameters
    ----------
    arm : SerialArm
        The arm.

    Returns
    -------
    numpy.ndarray
    """
    n = arm.dof
    poses = arm.link_poses(np.zeros(n))
    axes = np.array([rot @ a for (rot, _), a in zip(poses, arm.joint_axis, strict=True)])
    frames = kernel_frames(axes, np.array([o for _, o in poses]))
    out = np.empty(12 * (n + 1))
    for i in range(n):
        (k_rot, k_org), (u_rot, u_org) = frames[i], poses[i]
        q_rot, q_pos = u_rot.T @ k_rot, u_rot.T @ (k_org - u_org)  # kernel frame in the link's frame
        out[12 * i : 12 * i + 9] = q_rot.reshape(-1)
        out[12 * i + 9 : 12 * i + 12] = -q_rot.T @ q_pos
        if i == n - 1:
            out[12 * n : 12 * n + 9] = q_rot.reshape(-1)
            out[12 * n + 9 :] = q_rot.T @ (arm.tool_offset - q_pos)
    return out


_PACKED: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def packed(arm) -> tuple[np.ndarray, np.ndarray]:
    """``(arm.parameters(), regressor_targets(arm))``, computed once per arm (its arrays are read-only)."""
    hit = _PACKED.get(arm)
    if hit is None:
        hit = _PACKED[arm] = (arm.parameters(), regressor_targets(arm))
    return hit


def _states(arm, q, dq, ddq) -> tuple[np.ndarray, np.ndarray, int]:
    """States (2 n T,) and accelerations (n T,) in the lane layout for T states given as (n,) or (T, n)."""
    n = arm.dof
    arrays = []
    for name, value in (("q", q), ("dq", dq), ("ddq", ddq)):
        a = np.asarray(value, dtype=float)
        if a.ndim == 1:
            a = a[None, :]
        if a.ndim != 2 or a.shape[1] != n or not np.all(np.isfinite(a)):
            raise ValueError(f"{name} has shape {np.shape(value)}; allowed: finite numbers, shape ({n},) or (T, {n})")
        arrays.append(a)
    count = arrays[0].shape[0]
    if any(a.shape[0] != count for a in arrays):
        raise ValueError(f"q, dq, ddq have {[a.shape[0] for a in arrays]} states; allowed: the same count")
    x = np.ascontiguousarray(np.concatenate([arrays[0].T, arrays[1].T]).reshape(-1))
    return x, np.ascontiguousarray(arrays[2].T.reshape(-1)), count


def _evaluate(arm, kernel, cols, q, dq, ddq) -> np.ndarray:
    n = arm.dof
    x, a, count = _states(arm, q, dq, ddq)
    out = np.empty(n * cols * count)
    scratch = np.empty(regressor_scratch_size(n) * count)
    kernel(*packed(arm), x, a, out, scratch, 0, count, count, n)
    y = out.reshape(n, cols, count).transpose(2, 0, 1)
    return y[0].copy() if np.ndim(q) == 1 else np.ascontiguousarray(y)


def payload_regressor(arm, q, dq, ddq) -> np.ndarray:
    """The payload regressor ``Y``: the torque (N m) a rigid load of parameters ``pi`` at the tool adds is ``Y pi``.

    Parameters
    ----------
    arm : SerialArm
        The arm.
    q, dq, ddq : array_like, shape (n,) or (T, n)
        Joint angles (rad), velocities (rad/s), accelerations (rad/s^2); T states at once.

    Returns
    -------
    numpy.ndarray, shape (n, 10) or (T, n, 10)
        Columns in the order of :mod:`payloadctl.arms.regressor` (units: N m per kg, per kg m, per kg m^2).
    """
    return _evaluate(arm, arm_payload_regressor_lanes, 10, q, dq, ddq)


def full_regressor(arm, q, dq, ddq) -> np.ndarray:
    """The full-arm regressor ``Y``, with ``Y @ arm_parameters(arm)`` the inverse dynamics (N m, no friction).

    Parameters
    ----------
    arm : SerialArm
        The arm.
    q, dq, ddq : array_like, shape (n,) or (T, n)
        Joint angles (rad), velocities (rad/s), accelerations (rad/s^2).

    Returns
    -------
    numpy.ndarray, shape (n, 10 n) or (T, n, 10 n)
        Block ``j`` (columns ``10 j .. 10 j + 9``) multiplies link ``j``'s parameters in its URDF frame.
    """
    return _evaluate(arm, arm_regressor_lanes, 10 * arm.dof, q, dq, ddq)


def _reference_states(arm, q, dq, v, a):
    """State (2 n T,), reference velocities and accelerations (n T,) each, and T, in the lane layout."""
    x, acc, count = _states(arm, q, dq, a)
    xv, _, again = _states(arm, q, v, a)
    if again != count:  # pragma: no cover - _states checks the counts of q and a, so of v too
        raise AssertionError
    return x, np.ascontiguousarray(xv[arm.dof * count :]), acc, count


def reference_payload_regressor(arm, q, dq, v, a) -> np.ndarray:
    """The payload regressor at a reference motion: ``Y_p(q, dq, v, a) pi`` is what a rigid load of parameters
    ``pi`` at the tool adds to ``M(q) a + C(q, dq) v + g(q)`` (N m), ``C`` the Christoffel factorisation.

    Parameters
    ----------
    arm : SerialArm
        The arm.
    q, dq : array_like, shape (n,) or (T, n)
        Joint angles (rad) and velocities (rad/s).
    v, a : array_like, shape (n,) or (T, n)
        Reference velocities (rad/s) and accelerations (rad/s^2); ``v = dq``, ``a = ddq`` give
        :func:`payload_regressor`.

    Returns
    -------
    numpy.ndarray, shape (n, 10) or (T, n, 10)
    """
    n = arm.dof
    x, vr, acc, count = _reference_states(arm, q, dq, v, a)
    out = np.empty(n * 10 * count)
    scratch = np.empty(reference_regressor_scratch_size(n) * count)
    arm_reference_payload_regressor_lanes(*packed(arm), x, vr, acc, out, scratch, 0, count, count, n)
    y = out.reshape(n, 10, count).transpose(2, 0, 1)
    return y[0].copy() if np.ndim(q) == 1 else np.ascontiguousarray(y)


def reference_dynamics(arm, q, dq, v, a, payload: float = 0.0) -> np.ndarray:
    """``M(q, m) a + C(q, dq, m) v + g(q, m)`` (N m, no friction), ``m`` a point mass at the tool, ``C`` the
    Christoffel factorisation (``dM/dt - 2 C`` skew-symmetric).

    Parameters
    ----------
    arm : SerialArm
        The arm.
    q, dq, v, a : array_like, shape (n,) or (T, n)
        Joint angles (rad), velocities (rad/s), reference velocities (rad/s) and accelerations (rad/s^2).
    payload : float
        Point mass at the tool, kg (>= 0).

    Returns
    -------
    numpy.ndarray, shape (n,) or (T, n)
    """
    if not (np.isfinite(payload) and payload >= 0.0):
        raise ValueError(f"payload={payload!r} is not allowed; allowed: a number >= 0 kg")
    n = arm.dof
    x, vr, acc, count = _reference_states(arm, q, dq, v, a)
    out = np.empty(n * count)
    scratch = np.empty(reference_dynamics_scratch_size(n) * count)
    m = np.full(count, float(payload))
    arm_reference_dynamics_lanes(packed(arm)[0], x, vr, acc, m, out, scratch, 0, count, count, n)
    tau = out.reshape(n, count).T
    return tau[0].copy() if np.ndim(q) == 1 else np.ascontiguousarray(tau)


def inertial_parameters(mass: float, com=(0.0, 0.0, 0.0), inertia=None) -> np.ndarray:
    """The 10 parameters of a body: ``mass`` (kg), centre of mass ``com`` (m) and ``inertia`` (3, 3) about it
    (kg m^2; default zero, a point mass), all in one frame; the inertia in ``pi`` is about the frame's origin.

    Returns
    -------
    numpy.ndarray, shape (10,)
    """
    c = np.asarray(com, dtype=float).reshape(3)
    ic = np.zeros((3, 3)) if inertia is None else np.asarray(inertia, dtype=float).reshape(3, 3)
    io = ic + mass * (float(c @ c) * np.eye(3) - np.outer(c, c))
    return np.array([mass, *(mass * c), io[0, 0], io[0, 1], io[1, 1], io[0, 2], io[1, 2], io[2, 2]])


def inertial_from_parameters(pi) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (kg), centre of mass (m) and inertia about it (kg m^2) of the 10 parameters ``pi``.

    Raises
    ------
    ValueError
        For a mass that is not > 0 (no centre of mass).
    """
    p = np.asarray(pi, dtype=float).reshape(10)
    m = float(p[0])
    if not m > 0.0:
        raise ValueError(f"pi[0]={m!r} (mass) is not allowed; allowed: a mass > 0 kg")
    c = p[1:4] / m
    io = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])
    return m, c, io - m * (float(c @ c) * np.eye(3) - np.outer(c, c))


def arm_parameters(arm) -> np.ndarray:
    """The links' parameters (10 n,), link ``j``'s in its URDF frame, as :func:`full_regressor` multiplies them."""
    return np.concatenate(
        [
            inertial_parameters(float(m), c, i)
            for m, c, i in zip(arm.link_mass, arm.link_com, arm.link_inertia, strict=True)
        ]
    )


def batch_inverse_dynamics(arm, q, dq, ddq, payload: float = 0.0) -> np.ndarray:
    """:meth:`~payloadctl.arms.SerialArm.inverse_dynamics` (N m, no friction) at T states at once, shape (T, n).

    Parameters
    ----------
    arm : SerialArm
        The arm.
    q, dq, ddq : array_like, shape (T, n)
        Joint angles (rad), velocities (rad/s), accelerations (rad/s^2).
    payload : float
        Point mass at the tool, kg (>= 0).
    """
    if not (np.isfinite(payload) and payload >= 0.0):
        raise ValueError(f"payload={payload!r} is not allowed; allowed: a number >= 0 kg")
    n = arm.dof
    x, a, count = _states(arm, q, dq, ddq)
    out = np.empty(n * count)
    scratch = np.empty(scratch_size(n) * count)
    m = np.full(count, float(payload))
    arm_inverse_dynamics_lanes(packed(arm)[0], x, a, m, out, scratch, 0, count, count, n)
    return np.ascontiguousarray(out.reshape(n, count).T)


def moved_parameters(pi, origin=(0.0, 0.0, 0.0), rotation=None) -> np.ndarray:
    """The 10 parameters of the same body in another frame ``B``, from those in frame ``A``.

    Parameters
    ----------
    pi : array_like, shape (10,)
        The body's parameters in frame ``A`` (inertia about ``A``'s origin).
    origin : array_like, shape (3,)
        ``B``'s origin in ``A``, m.
    rotation : array_like, shape (3, 3), optional
        ``B``'s axes as columns in ``A``'s coordinates (default: the same axes).

    Returns
    -------
    numpy.ndarray, shape (10,)
        The parameters in ``B`` (inertia about ``B``'s origin, ``B``'s axes). With a rotated tool frame, the payload
        regressor's parameters (last link's axes) are ``moved_parameters(pi_tool, rotation=R_tool)`` of the
        parameters ``pi_tool`` in the tool's axes, ``R_tool`` the tool axes in the last link's.
    """
    p = np.asarray(pi, dtype=float).reshape(10)
    r = np.eye(3) if rotation is None else np.asarray(rotation, dtype=float).reshape(3, 3)
    o = np.asarray(origin, dtype=float).reshape(3)
    m, h = float(p[0]), p[1:4]
    io = np.array([[p[4], p[5], p[7]], [p[5], p[6], p[8]], [p[7], p[8], p[9]]])

    # about B's origin, A's axes: I_B = I_A + S(o) S(h) + S(h) S(o) - m S(o) S(o), h_B = h - m o
    def skew(v):
        return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])

    so, sh = skew(o), skew(h)
    ib = r.T @ (io + so @ sh + sh @ so - m * so @ so) @ r
    hb = r.T @ (h - m * o)
    return np.array([m, *hb, ib[0, 0], ib[0, 1], ib[1, 1], ib[0, 2], ib[1, 2], ib[2, 2]])
