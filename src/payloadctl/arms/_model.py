"""``SerialArm``: a serial chain of revolute joints carrying a point-mass payload at its tool."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .. import _validate as v
from . import _kernels as k
from ._attach import Payload, attach, detach
from ._pack import pack
from ._spatial import axis_angle, check_inertial, rpy_matrix
from ._urdf import urdf_fields
from .regressor import full_regressor, payload_regressor


def _array(name: str, value, shape: tuple[int, ...], allow_inf: bool = False) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.shape != shape:
        raise ValueError(f"{name} has shape {a.shape}; allowed: shape {shape}")
    bad = np.isnan(a) if allow_inf else ~np.isfinite(a)
    if bad.any():
        i = tuple(int(j) for j in np.argwhere(bad)[0])
        raise ValueError(f"{name}{list(i)}={float(a[i])!r} is not allowed; allowed: a finite number")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class SerialArm:
    """A fixed-base serial chain of ``n`` revolute joints and a point-mass payload at its tool.

    Joint ``i`` moves link ``i`` relative to link ``i - 1`` (link ``-1`` is the fixed base): the frame of link
    ``i`` is the frame of link ``i - 1`` moved by the fixed transform (``joint_xyz[i]``, ``joint_rpy[i]``, as a
    URDF joint origin) and then turned by ``q[i]`` about ``joint_axis[i]``. The dynamics are

    ``M(q, m) ddq + b(q, dq, m) = tau - D dq``,  with ``b = C(q, dq) dq + g(q, m)`` (:meth:`bias`),

    ``D = diag(damping)`` the joint viscous friction, kept out of ``b`` (:meth:`friction_torque`), and ``m`` the
    payload (kg), a point mass at ``tool_offset`` in the frame of the last link. The payload is an argument of
    every method, not a field: it changes during a run.

    ==========  ======================  ========  ==============================
    symbol      meaning                 unit      bounds
    ==========  ======================  ========  ==============================
    q           joint angles            rad       [position_lower, position_upper]
    dq          joint velocities        rad/s     -
    tau         joint torques           N m       [-torque_limit, torque_limit]
    m           payload at the tool     kg        >= 0
    ==========  ======================  ========  ==============================

    The limits are data for the engine (saturation, divergence checks); the dynamics methods do not clip.

    Parameters
    ----------
    joint_xyz, joint_rpy : array_like, shape (n, 3)
        Fixed transform of each joint from its parent link's frame: translation (m) and roll-pitch-yaw (rad).
    joint_axis : array_like, shape (n, 3)
        Unit rotation axis of each joint in its link's frame.
    link_mass : array_like, shape (n,)
        Mass of each link, kg (>= 0).
    link_com : array_like, shape (n, 3)
        Centre of mass of each link in its frame, m.
    link_inertia : array_like, shape (n, 3, 3)
        Inertia of each link about its centre of mass, axes of its frame, kg m^2 (symmetric positive definite,
        or zero).
    damping : array_like, shape (n,), optional
        Joint viscous friction, N m s/rad (>= 0); default 0.
    torque_limit : array_like, shape (n,), optional
        Largest joint torque magnitude, N m (> 0, inf allowed); default inf.
    position_lower, position_upper : array_like, shape (n,), optional
        Joint position limits, rad (lower < upper, infinities allowed); default -inf, inf.
    gravity : array_like, shape (3,)
        Gravity acceleration in the base frame, m/s^2.
    tool_offset : array_like, shape (3,)
        Payload point in the frame of the last link, m.
    joint_names, link_names : tuple of str
        Names (from the URDF), for messages.
    name : str
        Name of the arm.
    attached : tuple
        The loads merged into links by :meth:`attach`, each ``(Payload, (mass, com, inertia) of the link
        before)``, in their order; () for none (the default). Set by :meth:`attach` and :meth:`detach` only.
    """

    joint_xyz: np.ndarray
    joint_rpy: np.ndarray
    joint_axis: np.ndarray
    link_mass: np.ndarray
    link_com: np.ndarray
    link_inertia: np.ndarray
    damping: np.ndarray = None  # type: ignore[assignment]  # None: the default, an array after __post_init__
    torque_limit: np.ndarray = None  # type: ignore[assignment]  # None: the default, an array after __post_init__
    position_lower: np.ndarray = None  # type: ignore[assignment]  # None: the default, an array after __post_init__
    position_upper: np.ndarray = None  # type: ignore[assignment]  # None: the default, an array after __post_init__
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    tool_offset: np.ndarray = field(default_factory=lambda: np.zeros(3))
    joint_names: tuple[str, ...] = ()
    link_names: tuple[str, ...] = ()
    name: str = "arm"
    attached: tuple = ()

    def __post_init__(self) -> None:
        mass = np.atleast_1d(np.array(self.link_mass, dtype=float))
        n = mass.shape[0]
        if mass.ndim != 1 or n < 1:
            raise ValueError(f"link_mass={self.link_mass!r} is not allowed; allowed: a 1-D array of n >= 1 masses")
        s = object.__setattr__
        s(self, "joint_names", tuple(self.joint_names) or tuple(f"joint{i + 1}" for i in range(n)))
        s(self, "link_names", tuple(self.link_names) or tuple(f"link{i + 1}" for i in range(n)))
        for attr in ("joint_names", "link_names"):
            if len(getattr(self, attr)) != n:
                raise ValueError(f"{attr}={getattr(self, attr)!r} is not allowed; allowed: {n} names")
        s(self, "joint_xyz", _array("joint_xyz", self.joint_xyz, (n, 3)))
        s(self, "joint_rpy", _array("joint_rpy", self.joint_rpy, (n, 3)))
        axis = _array("joint_axis", self.joint_axis, (n, 3))
        norms = np.linalg.norm(axis, axis=1)
        for i in range(n):
            if not abs(norms[i] - 1.0) < 1e-6:
                raise ValueError(
                    f"joint '{self.joint_names[i]}': axis={axis[i].tolist()!r} is not allowed; allowed: a unit vector"
                )
        s(self, "joint_axis", _array("joint_axis", axis / norms[:, None], (n, 3)))
        s(self, "link_mass", _array("link_mass", mass, (n,)))
        s(self, "link_com", _array("link_com", self.link_com, (n, 3)))
        s(self, "link_inertia", _array("link_inertia", self.link_inertia, (n, 3, 3)))
        for i in range(n):
            check_inertial(f"link '{self.link_names[i]}'", float(self.link_mass[i]), self.link_inertia[i])
        defaults = {"damping": 0.0, "torque_limit": np.inf, "position_lower": -np.inf, "position_upper": np.inf}
        for attr, default in defaults.items():
            value = getattr(self, attr)
            s(self, attr, _array(attr, np.full(n, default) if value is None else value, (n,), allow_inf=True))
        for i in range(n):
            where = f"joint '{self.joint_names[i]}'"
            d, t = float(self.damping[i]), float(self.torque_limit[i])
            lo, hi = float(self.position_lower[i]), float(self.position_upper[i])
            if not (math.isfinite(d) and d >= 0.0):
                raise ValueError(f"{where}: damping={d!r} is not allowed; allowed: a finite number >= 0 N m s/rad")
            if not t > 0.0:
                raise ValueError(f"{where}: torque_limit={t!r} is not allowed; allowed: a number > 0 N m (or inf)")
            if not lo < hi:
                raise ValueError(f"{where}: position limits [{lo!r}, {hi!r}] are not allowed; allowed: lower < upper")
        s(self, "gravity", _array("gravity", self.gravity, (3,)))
        s(self, "tool_offset", _array("tool_offset", self.tool_offset, (3,)))
        s(self, "attached", tuple(self.attached))
        for record in self.attached:
            if not (isinstance(record, tuple) and len(record) == 2 and isinstance(record[0], Payload)):
                raise ValueError(f"attached has {record!r}; allowed: records made by SerialArm.attach")

    @classmethod
    def from_urdf(
        cls, path, tool_offset=(0.0, 0.0, 0.0), tool_link: str | None = None, lock=None, lock_beyond_tool=False
    ) -> SerialArm:
        """Read an arm from a URDF file (see :func:`payloadctl.arms.read_urdf` for the subset read).

        Parameters
        ----------
        path : str or path-like
            The URDF file.
        tool_offset : array_like, shape (3,)
            Payload point, m, in the frame of ``tool_link`` (default: the last moving link).
        tool_link : str or None
            A link rigidly fixed to the last moving link (e.g. a flange frame); None for the last moving link.
        lock : dict of str to float, optional
            Movable joints held at a position (rad or m), folded in as fixed ones.
        lock_beyond_tool : bool
            Also hold every movable joint not between the base and ``tool_link`` (at ``lock``'s value or 0).

        Returns
        -------
        SerialArm
        """
        return read_urdf(
            path, tool_offset=tool_offset, tool_link=tool_link, lock=lock, lock_beyond_tool=lock_beyond_tool
        )

    @property
    def dof(self) -> int:
        """Number of joints ``n``."""
        return int(self.link_mass.shape[0])

    def parameters(self) -> np.ndarray:
        """The kernel parameter vector, shape (``7 + 17 n``,): see :mod:`payloadctl.arms._kernels`.

        The kernels work in modified Denavit-Hartenberg frames, computed here from the URDF-style transforms
        (``_pack.py``): z along each joint's axis, x along the common normal to the next one, so that every
        fixed rotation is ``Rx(alpha) Rz(theta)``.
        """
        return pack(self, k.HEAD, k.BLOCK)

    # --- one state, for inspection and tests (the kernels with one lane) -------------------------------------
    def _state(self, q, dq=None) -> np.ndarray:
        n = self.dof
        x = np.zeros(2 * n)
        x[:n] = _vector("q", q, n)
        if dq is not None:
            x[n:] = _vector("dq", dq, n)
        return x

    def _payload(self, payload: float) -> np.ndarray:
        return np.array([v.nonnegative("payload", payload, "kg")])

    def mass_matrix(self, q, payload: float = 0.0) -> np.ndarray:
        """Joint-space inertia ``M(q, m)``, kg m^2, shape (n, n), for joint angles ``q`` (rad, shape (n,))."""
        n = self.dof
        out = np.empty(n * n)
        scratch = np.empty(k.scratch_size(n))
        k.arm_mass_matrix_lanes(self.parameters(), self._state(q), self._payload(payload), out, scratch, 0, 1, 1, n)
        return out.reshape(n, n)

    def bias(self, q, dq, payload: float = 0.0) -> np.ndarray:
        """``b = C(q, dq) dq + g(q)``, N m, shape (n,): the torque that gives ``ddq = 0`` without friction."""
        n = self.dof
        out = np.empty(n)
        scratch = np.empty(k.scratch_size(n))
        k.arm_bias_lanes(self.parameters(), self._state(q, dq), self._payload(payload), out, scratch, 0, 1, 1, n)
        return out

    def inverse_dynamics(self, q, dq, ddq, payload: float = 0.0) -> np.ndarray:
        """``M ddq + C dq + g``, N m, shape (n,), for accelerations ``ddq`` (rad/s^2); friction not included."""
        n = self.dof
        out = np.empty(n)
        scratch = np.empty(k.scratch_size(n))
        a = _vector("ddq", ddq, n)
        k.arm_inverse_dynamics_lanes(
            self.parameters(), self._state(q, dq), a, self._payload(payload), out, scratch, 0, 1, 1, n
        )
        return out

    def forward_dynamics(self, q, dq, tau, payload: float = 0.0) -> np.ndarray:
        """Joint accelerations ``ddq = M^-1 (tau - D dq - b)``, rad/s^2, shape (n,), for torques ``tau`` (N m).

        The joint friction ``D dq`` acts (set ``damping`` to zero to remove it); ``tau`` is not clipped.
        """
        n = self.dof
        out = np.empty(n)
        scratch = np.empty(k.scratch_size(n))
        t = _vector("tau", tau, n)
        k.arm_accel_lanes(self.parameters(), self._state(q, dq), t, self._payload(payload), out, scratch, 0, 1, 1, n)
        return out

    def attach(self, payload: Payload) -> SerialArm:
        """This arm with a rigid load merged into one of its links; :meth:`detach` undoes it exactly.

        Parameters
        ----------
        payload : Payload
            Mass (kg), centre of mass (m, in the holding link's URDF frame), inertia about it (kg m^2) and the
            link (index or name).

        Returns
        -------
        SerialArm
            A new arm (this one is unchanged): the link's mass, centre of mass and inertia those of the link and
            the load as one rigid body; the link's values before are kept in ``attached``.
        """
        return attach(self, payload)

    def detach(self, name: str | None = None) -> SerialArm:
        """This arm without the attached load ``name`` (None: the last one attached).

        The links get back the values they had before the first load bit for bit, and the other loads are
        attached again in their order: detaching every load gives arrays equal (``np.array_equal``) to the arm's
        before any :meth:`attach`.

        Raises
        ------
        ValueError
            If no load of that name is attached.
        """
        return detach(self, name)

    def payload_regressor(self, q, dq, ddq) -> np.ndarray:
        """The payload regressor ``Y`` (n x 10): ``Y @ pi`` is the torque (N m) that a rigid load adds to
        :meth:`inverse_dynamics`, ``pi`` its 10 parameters at the tool frame (origin ``tool_offset``, axes of the
        last link): ``(m, m c (3), Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`` in kg, kg m, kg m^2 (inertia about the tool
        point), see :mod:`payloadctl.arms.regressor`. ``q``, ``dq``, ``ddq``: rad, rad/s, rad/s^2, shape (n,) or
        (T, n) for T states (then Y has shape (T, n, 10))."""
        return payload_regressor(self, q, dq, ddq)

    def regressor(self, q, dq, ddq) -> np.ndarray:
        """The full-arm regressor ``Y`` (n x 10 n): ``Y @ pi`` is :meth:`inverse_dynamics` without payload (N m),
        block ``j`` of ``pi`` link ``j``'s parameters in its URDF frame (about joint ``j``'s origin, as
        Pinocchio's ``computeJointTorqueRegressor``). Arguments as :meth:`payload_regressor`."""
        return full_regressor(self, q, dq, ddq)

    def friction_torque(self, dq) -> np.ndarray:
        """Joint viscous friction torque ``D dq``, N m, shape (n,), that opposes the motion."""
        return self.damping * _vector("dq", dq, self.dof)

    @property
    def reach(self) -> float:
        """Largest distance of the tool from the first joint's axis, m: the lengths of the joint offsets after the
        first and of the tool offset, added (an upper bound, reached when the links line up)."""
        return float(np.linalg.norm(self.joint_xyz[1:], axis=1).sum() + np.linalg.norm(self.tool_offset))

    def link_poses(self, q) -> list[tuple[np.ndarray, np.ndarray]]:
        """Rotation (3, 3) and origin (3,) of every link frame in the base frame (m), from the URDF transforms."""
        qs = _vector("q", q, self.dof)
        rot, pos = np.eye(3), np.zeros(3)
        out = []
        for i in range(self.dof):
            pos = pos + rot @ self.joint_xyz[i]
            rot = rot @ rpy_matrix(self.joint_rpy[i]) @ axis_angle(self.joint_axis[i], qs[i])
            out.append((rot, pos))
        return out

    def tool_position(self, q) -> np.ndarray:
        """Payload point in the base frame, m, shape (3,), for joint angles ``q`` (rad)."""
        rot, pos = self.link_poses(q)[-1]
        return pos + rot @ self.tool_offset

    def energy(self, q, dq, payload: float = 0.0) -> float:
        """Kinetic plus potential energy, J: ``dq' M dq / 2 - sum_i m_i gravity . c_i(q)`` (payload included)."""
        n = self.dof
        x = self._state(q, dq)
        kinetic = 0.5 * float(x[n:] @ self.mass_matrix(x[:n], payload) @ x[n:])
        potential = 0.0
        for i, (rot, pos) in enumerate(self.link_poses(x[:n])):
            potential -= float(self.link_mass[i]) * float(self.gravity @ (pos + rot @ self.link_com[i]))
        potential -= float(self._payload(payload)[0]) * float(self.gravity @ self.tool_position(x[:n]))
        return kinetic + potential


def _vector(name: str, value, n: int) -> np.ndarray:
    a = np.ascontiguousarray(value, dtype=float).reshape(-1)
    if a.size != n or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}={value!r} is not allowed; allowed: {n} finite numbers")
    return a


def read_urdf(
    path, tool_offset=(0.0, 0.0, 0.0), tool_link: str | None = None, gravity=(0.0, 0.0, -9.81), lock=None,
    lock_beyond_tool: bool = False,
):  # fmt: skip
    """Read a :class:`SerialArm` from the URDF file ``path``.

    Torque limits: ``effort="0"``, a ``<limit>`` without ``effort`` and a joint without ``<limit>`` mean no torque
    limit (``inf``); a revolute joint without ``<limit>`` also has no position limits (the module
    ``payloadctl.arms._urdf`` lists what is read).

    Parameters
    ----------
    path : str or path-like
        The URDF file.
    tool_offset : array_like, shape (3,)
        Payload point, m, in the frame of ``tool_link``.
    tool_link : str or None
        A link rigidly fixed to the last moving link; None: the last moving link itself.
    gravity : array_like, shape (3,)
        Gravity in the base frame, m/s^2 (URDF has none).
    lock : dict of str to float, optional
        Movable joints (revolute, continuous, prismatic) held at a position, rad or m (within their limits),
        folded in as fixed joints at that pose, as Pinocchio's ``buildReducedModel`` does.
    lock_beyond_tool : bool
        With ``tool_link``: also hold every movable joint not between the base and ``tool_link`` (a gripper's
        fingers), at its ``lock`` value or 0; the rigid remainder joins the inertia of the link it rides on.

    Returns
    -------
    SerialArm
        ``tool_offset`` converted to the frame of the last moving link.

    Raises
    ------
    ValueError
        One line naming the element (and its name): a joint type other than revolute, continuous, prismatic or
        fixed, a prismatic joint in the chain, a ``lock`` naming a joint that is missing, fixed or out of its
        limits, a negative ``effort``, a joint naming a missing link, a link attached by no joint, a branched
        chain, a negative mass, an inertia that is not positive definite, a ``tool_link`` that does not exist or
        does not ride on the last moving link.
    """
    return SerialArm(**urdf_fields(path, tool_offset, tool_link, gravity, lock, lock_beyond_tool))
