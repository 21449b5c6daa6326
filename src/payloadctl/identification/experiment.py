"""Simulated identification runs: the torque logs an arm carrying a load along an excitation would give.

The log is exact inverse dynamics, not a forward simulation: along the trajectory ``q(t)`` (closed-form
velocities and accelerations), the measured torque is that of the arm with the load attached
(:meth:`~payloadctl.arms.SerialArm.attach`), plus joint friction ``D dq``, plus Gaussian noise of standard
deviation ``noise * rms_j`` on joint ``j`` (``rms_j`` the root mean square of the noiseless torque of joint ``j``
over the log). The joint positions, velocities and accelerations are exact (noise on torques only).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..arms.regressor import batch_inverse_dynamics, inertial_parameters


@dataclass(frozen=True, eq=False)
class TorqueLog:
    """Samples of a run.

    Parameters
    ----------
    t : numpy.ndarray, shape (T,)
        Times, s.
    q, dq, ddq : numpy.ndarray, shape (T, n)
        Joint angles (rad), velocities (rad/s), accelerations (rad/s^2).
    tau : numpy.ndarray, shape (T, n)
        Measured joint torques, N m.
    sigma : numpy.ndarray, shape (n,)
        Standard deviation of the noise that was added to each joint's torque, N m.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    ddq: np.ndarray
    tau: np.ndarray
    sigma: np.ndarray


def tool_load(arm, mass: float, com=(0.0, 0.0, 0.0), inertia=None, name: str = "load"):
    """A load held by the last link, and its parameters at the tool frame.

    Parameters
    ----------
    arm : SerialArm
        The arm.
    mass : float
        kg (> 0).
    com : array_like, shape (3,)
        Centre of mass from the tool point, m (the last link's axes).
    inertia : array_like, shape (3, 3), optional
        Inertia about the centre of mass, kg m^2 (default a point mass).
    name : str
        Name of the :class:`~payloadctl.arms.Payload`.

    Returns
    -------
    tuple of (Payload, numpy.ndarray)
        The :class:`~payloadctl.arms.Payload` for :meth:`~payloadctl.arms.SerialArm.attach` and its 10
        parameters ``pi`` (the payload regressor's, shape (10,)).
    """
    from ..arms import Payload

    c = np.asarray(com, dtype=float).reshape(3)
    load = Payload(mass, arm.tool_offset + c, inertia, link=-1, name=name)
    return load, inertial_parameters(load.mass, c, load.inertia)


def simulate_log(arm, trajectory, loads, duration: float = 10.0, rate: float = 1000.0, noise: float = 0.01, seed=0):
    """A torque log of ``arm`` along ``trajectory`` carrying ``loads``.

    Parameters
    ----------
    arm : SerialArm
        The arm without the load.
    trajectory : FourierTrajectory
        The motion.
    loads : Payload or sequence of (float, Payload or None)
        One load for the whole run, or ``(start time s, load)`` pairs in increasing time (None: no load).
    duration : float
        s (> 0).
    rate : float
        Samples per second (> 0).
    noise : float
        Relative torque noise (>= 0): the standard deviation on joint ``j`` is ``noise`` times the root mean
        square of its noiseless torque.
    seed : int
        Seed of the noise.

    Returns
    -------
    TorqueLog
    """
    if not (np.isfinite(duration) and duration > 0.0 and np.isfinite(rate) and rate > 0.0):
        raise ValueError(f"duration={duration!r}, rate={rate!r} are not allowed; allowed: numbers > 0 (s, 1/s)")
    if not (np.isfinite(noise) and noise >= 0.0):
        raise ValueError(f"noise={noise!r} is not allowed; allowed: a number >= 0 (relative)")
    t = np.arange(int(round(duration * rate))) / rate
    q, dq, ddq = trajectory.evaluate(t)
    pieces = [(0.0, loads)] if not isinstance(loads, list | tuple) else list(loads)
    tau = np.empty_like(q)
    for k, (start, load) in enumerate(pieces):
        end = pieces[k + 1][0] if k + 1 < len(pieces) else np.inf
        sel = (t >= start) & (t < end)
        if sel.any():
            held = arm if load is None else arm.attach(load)
            tau[sel] = batch_inverse_dynamics(held, q[sel], dq[sel], ddq[sel]) + arm.damping * dq[sel]
    rms = np.sqrt(np.mean(tau**2, axis=0))
    sigma = noise * rms
    tau = tau + np.random.default_rng(seed).normal(size=tau.shape) * sigma
    return TorqueLog(t, q, dq, ddq, tau, sigma)
