"""One simulated identification, end to end: design the excitation, log the torques, estimate the load three ways."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .batch import PayloadEstimate, least_squares, payload_torque, weighted_least_squares
from .excitation import ExcitationDesign, design_excitation
from .experiment import TorqueLog, simulate_log, tool_load

PARAMETER_NAMES = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")
"""Names of the 10 parameters in the regressor's order (kg, kg m, kg m^2 about the tool point)."""


@dataclass(frozen=True, eq=False)
class IdentificationRun:
    """The pieces of :func:`identify_tool_load`.

    Parameters
    ----------
    design : ExcitationDesign
        The excitation.
    log : TorqueLog
        The simulated measurements.
    truth : numpy.ndarray, shape (10,)
        The load's parameters at the tool frame.
    tau_p : numpy.ndarray, shape (T, n)
        The load's torque from the log, N m.
    estimates : dict of str to PayloadEstimate
        ``"ls"``, ``"wls"`` and, with cvxpy installed, ``"consistent"``.
    notes : list of str
        What was left out and why.
    """

    design: ExcitationDesign
    log: TorqueLog
    truth: np.ndarray
    tau_p: np.ndarray
    estimates: dict[str, PayloadEstimate]
    notes: list[str] = field(default_factory=list)

    def errors(self, method: str) -> tuple[float, float]:
        """Relative mass error and largest centre-of-mass error (m) over the identified first moments of the
        estimate ``method``."""
        est = self.estimates[method]
        com = [k - 1 for k in (1, 2, 3) if k in est.columns]
        c_err = float(np.abs(est.com - self.truth[1:4] / self.truth[0])[com].max()) if com else float("nan")
        return abs(est.mass - self.truth[0]) / self.truth[0], c_err


def identify_tool_load(
    arm,
    mass: float,
    com=(0.0, 0.0, 0.0),
    inertia=None,
    duration: float = 10.0,
    rate: float = 1000.0,
    noise: float = 0.01,
    seed: int = 0,
    maxiter: int = 30,
    samples: int = 100,
) -> IdentificationRun:
    """Design an excitation for ``arm``, simulate its log carrying the load, and estimate the load.

    Parameters
    ----------
    arm : SerialArm
        The arm (known), without the load.
    mass : float
        The load's mass, kg (> 0).
    com : array_like, shape (3,)
        Its centre of mass from the tool point, m (last link's axes).
    inertia : array_like, shape (3, 3), optional
        Its inertia about the centre of mass, kg m^2 (default a point mass).
    duration : float
        Length of the log, s (one period of the excitation).
    rate : float
        Samples per second.
    noise : float
        Relative torque noise (:func:`~payloadctl.identification.simulate_log`).
    seed : int
        Seed of the excitation's start and of the noise.
    maxiter, samples : int
        Of :func:`~payloadctl.identification.design_excitation`.

    Returns
    -------
    IdentificationRun
    """
    design = design_excitation(arm, period=duration, seed=seed, maxiter=maxiter, samples=samples)
    load, truth = tool_load(arm, mass, com, inertia)
    log = simulate_log(arm, design.trajectory, load, duration=duration, rate=rate, noise=noise, seed=seed + 1)
    y = arm.payload_regressor(log.q, log.dq, log.ddq)
    tau_p = payload_torque(arm, log.q, log.dq, log.ddq, log.tau)
    estimates = {"ls": least_squares(y, tau_p), "wls": weighted_least_squares(y, tau_p)}
    notes = []
    try:
        from .consistent import consistent_estimate

        estimates["consistent"] = consistent_estimate(y, tau_p)
    except ImportError as exc:
        notes.append(f"consistent estimate left out: {exc} (pip install payloadctl[identify])")
    return IdentificationRun(design, log, truth, tau_p, estimates, notes)
