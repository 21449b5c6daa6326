"""Closed-loop control of a serial arm: joint laws, the controller structure, scenarios, single runs and batches.

One kernel (:func:`payloadctl.arms._loop.run_arm_lanes`) serves a single run and a batch: a single run is a batch
of one. Each joint is a lane of the simulation engine with its own law instance (any law of the registry for a
second-order plant whose ``model_plant()`` is None), so schedules, the prefilter, the metrics and the control laws
are the engine's own; see ``_loop.py``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from enum import IntEnum
from pathlib import Path
from types import ModuleType

import numba
import numpy as np

from .. import _validate as v
from .. import metrics as mt
from .._exact import exact, exact_module
from ..controllers import adaptive_ct
from ..controllers.adaptive_ct import PARAMETERS, PayloadAdaptation, SlotineLi
from ..schedules import Schedule, pack
from ..simulation.batch import run_ranges
from ..simulation.engine import law_tag, prefilter_matrices_sampled
from . import _loop
from ._model import SerialArm
from .regressor import regressor_targets


class Structure(IntEnum):
    """How the joint laws' outputs become joint torques."""

    DECENTRALISED = _loop.DECENTRALISED  #: each law's output is its joint's torque, N m
    COMPUTED_TORQUE = _loop.COMPUTED_TORQUE  #: outputs are accelerations v; tau = M v + C dq + g + D dq
    GRAVITY_COMPENSATION = _loop.GRAVITY_COMPENSATION  #: tau = u + g(q, m)
    #: tau = M(q) q_r'' + C(q, dq) q_r' + g(q) of the links + Y_p pi_hat + D dq + u, pi_hat adapted (Slotine-Li)
    ADAPTIVE_COMPUTED_TORQUE = _loop.ADAPTIVE_COMPUTED_TORQUE


@dataclass(frozen=True)
class ArmController:
    """Controller of an arm: one control law per joint and the structure that turns their outputs into torques.

    Parameters
    ----------
    joints : tuple of controller dataclasses
        One law per joint, all of the same class and of order 2 (each with its own gains; state and error in
        rad, rad/s). Their outputs are N m (decentralised, gravity compensation) or rad/s^2 (computed torque).
        A law that evaluates a one-joint model plant (``model_plant()`` not None, e.g. an SMC with a
        ``nominal_plant``) is refused: on an arm give the SMC constant ``nominal_drift`` (rad/s^2) and
        ``nominal_gain`` (rad/s^2 per N m), the joint seen as an inertia. Under computed torque the laws see a
        unit double integrator as their model (f = 0, g = 1: what the inverse dynamics leaves of each joint).
    structure : Structure
        ``DECENTRALISED``, ``COMPUTED_TORQUE``, ``GRAVITY_COMPENSATION`` or ``ADAPTIVE_COMPUTED_TORQUE`` (its joint
        laws :class:`~payloadctl.controllers.adaptive_ct.SlotineLi`, outputs N m).
    model_payload : float or None
        Payload (kg) of the arm model used by computed torque and gravity compensation; None: the true payload
        m(t) (an oracle). Unused by decentralised control and refused by the adaptive structure (its payload is
        the estimate).
    adaptation : PayloadAdaptation or None
        The payload estimate's adaptation law (:class:`~payloadctl.controllers.adaptive_ct.PayloadAdaptation`):
        required by ``ADAPTIVE_COMPUTED_TORQUE``, refused by the other structures.
    """

    joints: tuple
    structure: Structure = Structure.DECENTRALISED
    model_payload: float | None = None
    adaptation: PayloadAdaptation | None = None

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "structure", Structure(self.structure))
        except ValueError:
            allowed = ", ".join(s.name for s in Structure)
            raise ValueError(f"structure={self.structure!r} is not allowed; allowed: {allowed}") from None
        joints = tuple(self.joints)
        if not joints:
            raise ValueError("joints=() is not allowed; allowed: one control law per joint")
        kinds = {type(j) for j in joints}
        if len(kinds) != 1:
            names = sorted(k.__name__ for k in kinds)
            raise ValueError(f"joints mix the laws {names}; allowed: one law class for every joint of an arm")
        for i, law in enumerate(joints):
            if getattr(law, "order", None) != 2:
                raise ValueError(f"joints[{i}] has order {getattr(law, 'order', None)!r}; allowed: 2 (q, dq)")
            if law.model_plant() is not None and self.structure != Structure.COMPUTED_TORQUE:
                raise ValueError(
                    f"joints[{i}] ({type(law).__name__}) evaluates a one-joint model plant; allowed on an arm: a law "
                    "without model_plant (an SMC with nominal_plant=None and constant nominal_drift, nominal_gain)"
                )
            if getattr(law.kernels, "MODEL_SENSITIVITY", False):
                raise ValueError(
                    f"joints[{i}] ({type(law).__name__}) estimates a payload per joint; not allowed on an arm"
                )
        object.__setattr__(self, "joints", joints)
        self._check_adaptation()
        if self.model_payload is not None:
            object.__setattr__(self, "model_payload", v.nonnegative("model_payload", self.model_payload, "kg"))

    def _check_adaptation(self) -> None:
        adaptive = self.structure == Structure.ADAPTIVE_COMPUTED_TORQUE
        if adaptive and not isinstance(self.adaptation, PayloadAdaptation):
            raise ValueError(
                f"adaptation={self.adaptation!r} is not allowed for ADAPTIVE_COMPUTED_TORQUE; allowed: a "
                "PayloadAdaptation"
            )
        if not adaptive and self.adaptation is not None:
            raise ValueError(
                f"adaptation={self.adaptation!r} is not allowed for {self.structure.name}; allowed: None (only "
                "ADAPTIVE_COMPUTED_TORQUE adapts a payload)"
            )
        if adaptive and self.model_payload is not None:
            raise ValueError(
                f"model_payload={self.model_payload!r} is not allowed for ADAPTIVE_COMPUTED_TORQUE; allowed: None "
                "(its model's payload is the estimate)"
            )
        if adaptive != isinstance(self.joints[0], SlotineLi):
            raise ValueError(
                f"joints of {type(self.joints[0]).__name__} with {self.structure.name} are not allowed; allowed: "
                "SlotineLi joint laws for ADAPTIVE_COMPUTED_TORQUE and only for it"
            )

    @classmethod
    def decentralised(cls, law, joints: int) -> ArmController:
        """The same law (gains) at each of ``joints`` joints; pass a tuple to ``ArmController`` for per-joint gains."""
        return cls(joints=(law,) * v.positive_int("joints", joints))

    @property
    def law(self):
        """The joints' law kernel module."""
        return self.joints[0].kernels


JOINT_ERROR_BOUND = math.pi / 2
"""Default joint error bound of an arm run, rad: a joint a quarter turn from its reference has lost it."""

TOOL_ERROR_FRACTION = 0.3
"""Default bound on the tool's distance from its reference point, as a fraction of the arm's reach (0.21 m for the
planar arm's 0.7 m). Chosen from the shipped laws on 100 cycles of ``two_link_payload`` (seed 2) without bounds:
every law that tracks (PID, PD plus gravity, computed torque) stays within 0.17 m (PID 0.11 m, PD plus gravity
0.17 m), while the cycles the SMC and the AFC lose swing the tool 0.3 to 1.0 m away."""


@dataclass(frozen=True, eq=False)
class ArmScenario:
    """One closed-loop run of an arm (SI units).

    Parameters
    ----------
    arm : SerialArm
        The arm (its torque limits saturate the input, its position limits bound the state).
    controller : ArmController
        One law per joint (``arm.dof`` of them) and the structure.
    setpoints : tuple of Schedule
        Joint set-points, rad, one per joint, each through the prefilter (as the one-joint engine).
    payload : Schedule
        Payload at the tool, kg.
    x0 : tuple of float or None
        Initial ``(q, dq)`` (rad, rad/s), 2 n numbers; None: at rest at the first set-points.
    duration, sample_time : float
        s; ``duration / sample_time`` a whole number.
    substeps : int
        RK4 steps per sample.
    prefilter_frequency : float
        rad/s, critically damped second-order prefilter of each set-point (0: none).
    max_error : float
        rad (> 0, inf allowed); a joint error beyond it ends the run as diverged (``ERROR_BOUND``). Default
        :data:`JOINT_ERROR_BOUND`.
    name : str
    max_tool_error : float or None
        m (> 0, inf allowed); a distance of the tool from its reference point beyond it ends the run as diverged
        (``ERROR_BOUND``: the arm is lost). None: :data:`TOOL_ERROR_FRACTION` of the arm's reach
        (:attr:`~payloadctl.arms.SerialArm.reach`).
    """

    arm: SerialArm
    controller: ArmController
    setpoints: tuple
    payload: Schedule = field(default_factory=lambda: Schedule.constant(0.0))
    x0: tuple | None = None
    duration: float = 10.0
    sample_time: float = 1e-3
    substeps: int = 1
    prefilter_frequency: float = 4.0
    max_error: float = JOINT_ERROR_BOUND
    name: str = "arm"
    max_tool_error: float | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.arm, SerialArm):
            raise ValueError(f"arm={self.arm!r} is not allowed; allowed: a SerialArm")
        if not isinstance(self.controller, ArmController):
            raise ValueError(f"controller={self.controller!r} is not allowed; allowed: an ArmController")
        n = self.arm.dof
        if len(self.controller.joints) != n:
            raise ValueError(
                f"controller has {len(self.controller.joints)} joint laws; allowed: {n} (the arm's joints)"
            )
        sps = tuple(Schedule.coerce(f"setpoints[{i}]", s) for i, s in enumerate(self.setpoints))
        if len(sps) != n:
            raise ValueError(f"setpoints has {len(sps)} schedules; allowed: {n} (one per joint)")
        object.__setattr__(self, "setpoints", sps)
        pay = Schedule.coerce("payload", self.payload)
        if min(pay.values) < 0:
            raise ValueError(f"payload={pay.values!r} is not allowed; allowed: masses >= 0 kg")
        object.__setattr__(self, "payload", pay)
        start = [s.values[0] for s in sps] + [0.0] * n if self.x0 is None else self.x0
        x0 = v.finite_array("x0", start)
        if x0.size != 2 * n:
            raise ValueError(f"x0={x0.tolist()!r} has {x0.size} components; allowed: {2 * n} (q and dq)")
        object.__setattr__(self, "x0", tuple(x0.tolist()))
        T, Ts = v.positive("duration", self.duration, "s"), v.positive("sample_time", self.sample_time, "s")
        N = int(round(T / Ts))
        if N < 1 or abs(N * Ts - T) > 1e-9 * T:
            raise ValueError(
                f"sample_time={self.sample_time!r} does not divide duration={self.duration!r}; allowed: a whole number"
            )
        v.positive_int("substeps", self.substeps)
        v.nonnegative("prefilter_frequency", self.prefilter_frequency, "rad/s")
        if not float(self.max_error) > 0:
            raise ValueError(f"max_error={self.max_error!r} is not allowed; allowed: a number > 0 (rad) or inf")
        if self.max_tool_error is None:
            object.__setattr__(self, "max_tool_error", TOOL_ERROR_FRACTION * self.arm.reach)
        elif not float(self.max_tool_error) > 0:
            raise ValueError(
                f"max_tool_error={self.max_tool_error!r} is not allowed; allowed: a number > 0 (m), inf, or None"
            )

    @property
    def samples(self) -> int:
        """N, the number of sample periods."""
        return int(round(self.duration / self.sample_time))


@dataclass
class ArmBatchResult:
    """Outcome of ``S`` arm runs of ``n`` joints; NaN metrics where a run diverged.

    Parameters
    ----------
    metrics : ndarray, shape (S, n, len(payloadctl.metrics.NAMES))
        Per joint, the one-joint engine's measures (rad; effort N^2 m^2 s; total variation N m;
        ``input_limit_share`` the share of the samples at which the joint's torque sat at its limit). The
        measured and state columns agree: the arm has no sensor model.
    tool_max_error, tool_mean_error : ndarray, shape (S,)
        Maximum and time mean of the tool's distance to the point its reference angles put it at, m.
    status : ndarray of int, shape (S,)
        Why each run ended (the values of ``payloadctl.Status``; 0: completed).
    last : ndarray of int, shape (S,)
        The sample at which each run ended.
    final_state : ndarray, shape (S, n, controller state size)
        Each joint law's state at the end.
    payload_estimate : ndarray, shape (S, 10), or None
        The adaptive structure's payload estimate at the end (where a run diverged: as it was then), the order of
        :mod:`payloadctl.arms.regressor` (kg, kg m, kg m^2); None for the other structures.
    """

    metrics: np.ndarray
    tool_max_error: np.ndarray
    tool_mean_error: np.ndarray
    status: np.ndarray
    last: np.ndarray
    final_state: np.ndarray
    payload_estimate: np.ndarray | None = None

    @property
    def ok(self) -> np.ndarray:
        return self.status == 0

    def column(self, name: str) -> np.ndarray:
        """Metric ``name`` (of ``metrics.NAMES``), shape (S, n)."""
        if name not in mt.NAMES:
            raise ValueError(f"metric {name!r} is not known; allowed: {', '.join(mt.NAMES)}")
        return self.metrics[:, :, mt.NAMES.index(name)]


@dataclass
class ArmRun:
    """One recorded arm run of ``N`` samples; NaN where a diverged run did not reach.

    Parameters
    ----------
    t : ndarray, shape (N + 1,)
        Sample times, s.
    q, dq : ndarray, shape (N + 1, n)
        Joint angles (rad) and velocities (rad/s).
    q_ref : ndarray, shape (N + 1, n)
        Reference angles from the prefilter, rad.
    torque : ndarray, shape (N + 1, n)
        Applied joint torques (after the limits, held over each sample), N m.
    payload : ndarray, shape (N + 1,)
        Payload at the tool, kg.
    tool_error : ndarray, shape (N + 1,)
        Distance of the tool to its reference point, m.
    result : ArmBatchResult
        The run's metrics and status (one scenario).
    payload_estimate : ndarray, shape (N + 1, 10), or None
        The adaptive structure's payload estimate at each sample (the one its torque used), None for the others.
    """

    t: np.ndarray
    q: np.ndarray
    dq: np.ndarray
    q_ref: np.ndarray
    torque: np.ndarray
    payload: np.ndarray
    tool_error: np.ndarray
    result: ArmBatchResult
    payload_estimate: np.ndarray | None = None


_LOOPS: dict = {}
_JOINT_LAWS: dict = {}


def _tag(law) -> str:
    """The name of ``law``'s arm loop: numba checks only the loop's own file for staleness, so it digests every file
    whose code the loop inlines (the arm's modules and the engine's helpers in simulation/; the law's sources are in
    the law's tag)."""
    here = Path(__file__).resolve().parent
    digest = hashlib.sha1()
    for f in [*sorted(here.glob("*.py")), *sorted((here.parent / "simulation").glob("*.py"))]:
        digest.update(f.read_bytes())
    return f"arm_{law_tag(law)}_{digest.hexdigest()[:8]}"


def joint_law(law) -> ModuleType:
    """``law`` as the arm loop calls it: its ``command`` and ``update``, and every kernel they call, compiled without
    fast-math flags, as the loop itself (``_jit.jit_exact_loop``), so that no operation of an arm's run depends on
    the CPU, the lanes or which loop compiled a shared kernel first (``payloadctl._exact``)."""
    if law not in _JOINT_LAWS:
        tag = _tag(law)
        own = {name: exact(getattr(law, name), tag=tag) for name in ("command", "update")}
        _JOINT_LAWS[law] = exact_module(law, own)  # a module: numba reads its attributes when it types the loop
    return _JOINT_LAWS[law]


def _kernel(law):
    """``run_arm_lanes`` compiled against ``law`` (cached on disk under a digest of the sources it inlines)."""
    if law not in _LOOPS:
        adapts = law is adaptive_ct  # the adaptive structure's law: its loop alone holds that structure's code
        _LOOPS[law] = exact(_loop.run_arm_lanes, {"law": joint_law(law), "ADAPTS_PAYLOAD": adapts}, tag=_tag(law))
    return _LOOPS[law]


def _shared(scenarios: Sequence[ArmScenario]) -> ArmScenario:
    """The first scenario, after checking that every scenario can share one kernel call with it."""
    s0 = scenarios[0]
    for i, s in enumerate(scenarios[1:], start=1):
        for name in ("duration", "sample_time", "substeps", "prefilter_frequency"):
            if getattr(s, name) != getattr(s0, name):
                raise ValueError(
                    f"scenarios[{i}].{name}={getattr(s, name)!r} differs from scenarios[0]'s {getattr(s0, name)!r}; "
                    "allowed: one value for a batch (run the others as another batch)"
                )
        if s.arm is not s0.arm:
            for name in ("parameters", "torque_limit", "position_lower", "position_upper"):
                a, b = getattr(s.arm, name), getattr(s0.arm, name)
                a, b = (a(), b()) if callable(a) else (a, b)
                if not np.array_equal(a, b):
                    raise ValueError(
                        f"scenarios[{i}].arm differs from scenarios[0]'s in its {name}; allowed: one arm for a batch"
                    )
        if s.controller.law is not s0.controller.law or s.controller.structure != s0.controller.structure:
            raise ValueError(
                f"scenarios[{i}] runs {type(s.controller.joints[0]).__name__} {s.controller.structure.name}, "
                f"scenarios[0] {type(s0.controller.joints[0]).__name__} {s0.controller.structure.name}; "
                "allowed: one law and structure for a batch"
            )
    return s0


def _rows(arrays: list[np.ndarray]) -> np.ndarray:
    """Stack per-row vectors; every law instance of one class packs the same sizes."""
    sizes = {a.size for a in arrays}
    if len(sizes) != 1:
        raise ValueError(f"the joint laws pack {sorted(sizes)} numbers; allowed: one size for a batch (same basis)")
    return np.stack([np.asarray(a, float).reshape(-1) for a in arrays])


def lane_count(runs: int) -> int:
    """Arms side by side in one thread for a batch of ``runs`` runs: 1 for one run, 4 below 32 runs, else 16 (three
    counts, each a compiled loop: one run, small batches, large ones)."""
    return 1 if runs == 1 else 4 if runs < 32 else 16


def run_arm_batch(scenarios: Sequence[ArmScenario], *, record: bool = False, threads: int | None = None, lanes=None):
    """Run arm scenarios in one kernel.

    Every scenario must share the arm, the law class and structure, the sampling and the prefilter (refused
    otherwise, naming the field); gains, set-points, payloads and x0 are per scenario.

    Parameters
    ----------
    scenarios : sequence of ArmScenario
        The runs.
    record : bool
        Record the trajectories (memory: about 8 (3 n + 2) (N + 1) bytes per run).
    threads : int or None
        Worker threads (None: numba's thread count).
    lanes : int or None
        Arms side by side in one thread (None: 1 for one run, 4 below 32 runs, else 16).

    Returns
    -------
    result : ArmBatchResult
        Metrics, tool errors and status of every run.
    recorded : tuple of ndarray or None
        With ``record``: states (S, N + 1, 2 n) in rad and rad/s, references (S, N + 1, n) in rad, torques
        (S, N + 1, n) in N m, payloads (S, N + 1) in kg, tool errors (S, N + 1) in m and the adaptive structure's
        payload estimates (S, N + 1, 10) (shape (S, N + 1, 0) for the other structures: nothing adapted).
    """
    scenarios = list(scenarios)
    if not scenarios:
        raise ValueError("scenarios is empty; allowed: at least one ArmScenario")
    s0 = _shared(scenarios)
    arm, n, S = s0.arm, s0.arm.dof, len(scenarios)
    laws = [law for s in scenarios for law in s.controller.joints]
    for what in ("layout", "work_size"):
        kinds = {getattr(law, what)() for law in laws}
        if len(kinds) > 1:
            found = sorted(map(str, kinds))
            raise ValueError(f"the joint laws differ in their {what} {found}; allowed: one for a batch")
    cp = _rows([law.parameters() for law in laws])
    bp = _rows([law.basis_parameters() for law in laws])
    cs = _rows([law.init_state() for law in laws])  # (rows, 0) for a static law
    work = laws[0].work_size()
    sched = [pack([s.payload, sp]) for s in scenarios for sp in s.setpoints]  # channels payload, set-point
    P = max(t.shape[1] for t, _ in sched)
    C = 5
    sch_t, sch_v = np.full((S * n, C, P), np.inf), np.zeros((S * n, C, P))
    for r, (t, vals) in enumerate(sched):
        sch_t[r, :, 0] = 0.0
        sch_t[r, :2, : t.shape[1]] = t
        sch_v[r, :2, : t.shape[1]] = vals
        sch_v[r, :2, t.shape[1] :] = vals[:, -1:]
    T, Ts = float(s0.duration), float(s0.sample_time)
    N = s0.samples
    events = [sorted({tt for sc in (s.payload, *s.setpoints) for tt in sc.times[1:] if tt < T}) for s in scenarios]
    E = max(len(e) for e in events) + 1
    ev_end, ev_ws = np.full((S, E), np.inf), np.full((S, E), np.inf)
    for i, e in enumerate(events):
        a, b = mt.windows(np.array(e, float), T)
        ev_end[i, : a.size], ev_ws[i, : b.size] = a, b
        ev_end[i, a.size :], ev_ws[i, b.size :] = a[-1], b[-1]
    omega = float(s0.prefilter_frequency)
    pf_a, pf_np, E_Ts = prefilter_matrices_sampled(2, omega, Ts)
    x0 = np.array([s.x0 for s in scenarios], float)
    xlo = np.r_[arm.position_lower, np.full(n, -np.inf)]
    xhi = np.r_[arm.position_upper, np.full(n, np.inf)]
    mp = np.array([np.nan if s.controller.model_payload is None else s.controller.model_payload for s in scenarios])
    max_error = np.repeat([float(s.max_error) for s in scenarios], n)
    end_start = mt.end_start_index(T, Ts)
    max_tool = np.array([float(s.max_tool_error) for s in scenarios])  # type: ignore[arg-type]  # a float here
    metrics = np.full((S * n, len(mt.NAMES)), np.nan)
    task = np.full((S, 2), np.nan)
    status, last = np.zeros(S, np.int64), np.zeros(S, np.int64)
    shape = (S, N + 1) if record else (1, 1)
    out_x = np.full((*shape, 2 * n), np.nan)
    out_ref, out_u = np.full((*shape, n), np.nan), np.full((*shape, n), np.nan)
    out_m, out_tool = np.full(shape, np.nan), np.full(shape, np.nan)
    adaptive = s0.controller.structure == Structure.ADAPTIVE_COMPUTED_TORQUE
    adaptation, out_est = _adaptation(arm, scenarios, shape if record and adaptive else (1, 1))
    args = (
        (arm.parameters(), x0, xlo, xhi, np.array(arm.torque_limit, float)),  # writeable, as after pickling: one type
        (cp, bp, cs, work, int(s0.controller.structure), mp, adaptation),
        (sch_t, sch_v),
        (Ts, N, int(s0.substeps), omega, pf_a, pf_np, E_Ts, max_error, max_tool, ev_end, ev_ws, end_start),
        (bool(record), out_x, out_ref, out_u, out_m, out_tool, metrics, task, status, last, out_est),
    )
    La = int(lanes) if lanes is not None else lane_count(S)
    run = _kernel(s0.controller.law)
    jt, lt = (0.0,) * n, (0.0,) * La
    workers = numba.get_num_threads() if threads is None else v.positive_int("threads", threads)
    run_ranges(run, (jt, lt), S, La, workers, args)  # the one-joint batches' dispatch
    result = ArmBatchResult(
        metrics=metrics.reshape(S, n, -1), tool_max_error=task[:, 0], tool_mean_error=task[:, 1],
        status=status, last=last, final_state=cs.reshape(S, n, -1),
        payload_estimate=adaptation[3] if adaptive else None,
    )  # fmt: skip
    est = out_est if adaptive else np.empty((S, N + 1, 0))  # no adapted parameters
    recorded = (out_x, out_ref, out_u, out_m, out_tool, est) if record else None
    return result, recorded


def _adaptation(arm, scenarios, shape) -> tuple[tuple, np.ndarray]:
    """The loop's ``(targets, gain, floor, estimate)`` of the scenarios' payload adaptation (zeros for a structure
    without one) and the array of recorded estimates of ``shape`` + (10,)."""
    S = len(scenarios)
    gain, estimate, floor = np.zeros((S, PARAMETERS)), np.zeros((S, PARAMETERS)), np.zeros(S)
    for i, s in enumerate(scenarios):
        ad = s.controller.adaptation
        if ad is not None:
            gain[i], estimate[i], floor[i] = ad.gains, ad.initial, ad.floor()
    return (regressor_targets(arm), gain, floor, estimate), np.full((*shape, PARAMETERS), np.nan)


def simulate_arm(scenario: ArmScenario) -> ArmRun:
    """One recorded run (the batch kernel with one lane).

    Parameters
    ----------
    scenario : ArmScenario
        The run.

    Returns
    -------
    ArmRun
        Its trajectories (SI units) and metrics.
    """
    result, (xs, qr, u, m, tool, est) = run_arm_batch([scenario], record=True, lanes=1)
    n = scenario.arm.dof
    t = np.arange(scenario.samples + 1) * scenario.sample_time
    return ArmRun(t, xs[0, :, :n], xs[0, :, n:], qr[0], u[0], m[0], tool[0], result, est[0] if est.shape[2] else None)


def with_controller(scenario: ArmScenario, controller: ArmController) -> ArmScenario:
    """``scenario`` with another controller (everything else as it is)."""
    return dataclasses.replace(scenario, controller=controller)
