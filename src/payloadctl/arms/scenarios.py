"""Arm scenarios (``two_link_payload``, ``six_joint_payload``), their controllers, Monte Carlo and league table.

Each scenario is a pick-and-place cycle: the arm moves to a pick pose, a load of mass m is attached at the tool
at ``t1`` (the payload schedule jumps 0 -> m), the arm carries it to a place pose and lets it go at ``t2``
(m -> 0), then returns. Monte Carlo draws m and the poses; every controller runs on the same draws.

Controllers (``ARM_CONTROLLERS``), gains derived from the joint inertias ``J_i = M_ii(q_home, m_nominal)`` and
the design knobs of :class:`~payloadctl.arms.ArmDesign` (one bandwidth ``w`` in rad/s per scenario, and a
few per law), which ``payloadctl tune`` searches:

- ``pid``: decentralised PID per joint, poles at ``-w`` for ``J_i ddq = tau`` (the ``PID.for_plant`` rule,
  integral gain times ``integral_fraction``);
- ``smc``: decentralised sliding mode (the paper's law per joint, model ``ddq = tau / J_i``, gain
  ``f min(tau_max, 100 J_i w^2)`` N m with ``f = 0.5``, a sat boundary layer of 1 rad/s: at 0.5 rad/s the two
  joints of the planar arm chatter, total variation of u 7.7e4 N m against 143 N m);
- ``afc``: decentralised adaptive fuzzy control (the paper's law per joint, basis over the joint angle,
  ``g`` initialised at ``1 / J_i``);
- ``ct_oracle``, ``ct_nominal``: centralised computed torque with the true payload and with a fixed nominal one;
- ``pd_gravity``: PD per joint plus the gravity torque of the model at the nominal payload;
- ``adaptive_ct``: adaptive computed torque (Slotine and Li): the links' model at the reference motion plus the
  payload's 10 inertial parameters, estimated on line from zero (``Lambda = w``, ``K_D,i = sliding_gain J_i w``, the
  estimate's rate ``adaptation_rate``).

Each is its law's :class:`~payloadctl.lawspec.ArmUse` (``LawSpec.arm``, declared in the law's module): the joint
laws from the inertias, torque limits and design, and the structure around them. ``pd_gravity`` is an arm
controller only (a spec without a one-joint ``default``, of class ``PID``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import _validate as v
from ..laws import arm_laws
from ..lawspec import ArmUse
from ..schedules import Schedule
from ._model import SerialArm
from .control import ArmBatchResult, ArmController, ArmScenario, Structure, run_arm_batch
from .cycle_file import case_fields, is_arm_file
from .design import ArmDesign
from .shipped import planar_2link, puma560


@dataclass(frozen=True)
class ArmCase:
    """A scenario family: the arm, the poses, timing, payload range (kg) and the controllers' design values.

    Parameters
    ----------
    name : str
    arm_factory : callable
        ``() -> SerialArm``.
    home, pick, place : tuple of float
        Poses of the cycle, rad (one angle per joint).
    pose_spread : float
        Monte Carlo spread of the pick and place poses, rad.
    mass : float
        The nominal cycle's load, kg.
    mass_range : (float, float)
        Monte Carlo range of the load, kg.
    nominal_payload : float
        The model-based laws' fixed payload, kg.
    bandwidth : float
        The controllers' bandwidth, rad/s.
    times : tuple of float
        Move to pick, attach, move to place, release, return, s.
    duration : float
        s.
    design : ArmDesign or None
        The controllers' design knobs (None: :class:`ArmDesign` at ``bandwidth``).
    """

    name: str
    arm_factory: Callable[[], SerialArm]
    home: tuple
    pick: tuple
    place: tuple
    pose_spread: float  # rad, Monte Carlo spread of the pick and place poses
    mass: float  # kg, the load of the nominal scenario
    mass_range: tuple[float, float]  # kg, Monte Carlo range
    nominal_payload: float  # kg, the model-based laws' fixed payload
    bandwidth: float  # rad/s
    times: tuple  # s: move to pick, attach, move to place, release, return
    duration: float  # s
    design: ArmDesign | None = None  # the controllers' design knobs; None: ArmDesign(bandwidth)

    def arm(self) -> SerialArm:
        return self.arm_factory()

    def default_design(self) -> ArmDesign:
        """The controllers' design knobs: ``design``, else the defaults at ``bandwidth``."""
        return ArmDesign(bandwidth=self.bandwidth) if self.design is None else self.design


CASES = {
    "two_link_payload": ArmCase(
        "two_link_payload",
        planar_2link,
        home=(0.0, 0.0),
        pick=(-0.6, 1.2),
        place=(0.7, 0.6),
        pose_spread=0.3,
        mass=2.0,
        mass_range=(0.5, 4.0),
        nominal_payload=1.0,
        bandwidth=15.0,
        times=(0.5, 2.0, 2.5, 5.0, 5.5),
        duration=8.0,
    ),
    "six_joint_payload": ArmCase(
        "six_joint_payload",
        puma560,
        home=(0.0, -0.5, 0.5, 0.0, 0.3, 0.0),
        pick=(0.8, -0.2, 0.9, 0.3, -0.5, 0.4),
        place=(-0.6, -0.8, 0.3, -0.3, 0.6, -0.4),
        pose_spread=0.2,
        mass=2.0,
        mass_range=(0.0, 4.0),
        nominal_payload=1.0,
        bandwidth=10.0,
        times=(0.5, 2.0, 2.5, 4.5, 5.0),
        duration=7.0,
    ),
}
"""Arm scenario families by name."""


def _inertias(arm: SerialArm, case: ArmCase) -> np.ndarray:
    return np.diag(arm.mass_matrix(np.array(case.home), case.nominal_payload)).copy()


def _arm_use(name: str) -> ArmUse:
    for spec in arm_laws():
        if spec.name == name and spec.arm is not None:  # always an arm use (arm_laws); for the type checker
            return spec.arm
    raise ValueError(f"controller={name!r} is not known for arms; allowed: {', '.join(ARM_CONTROLLERS)}")


ARM_CONTROLLERS = tuple(spec.name for spec in arm_laws())
"""Controller names of the arm scenarios: the laws of :func:`payloadctl.laws.all_laws` with an ``arm`` use."""


def arm_controller(name: str, arm: SerialArm, case: ArmCase, design=None) -> ArmController:
    """The controller ``name`` of :data:`ARM_CONTROLLERS` for ``arm``, its gains from the joint inertias of ``case``.

    Parameters
    ----------
    name : str
        One of :data:`ARM_CONTROLLERS`.
    arm : SerialArm
    case : ArmCase
        Its home pose and nominal payload give the joint inertias ``J_i = M_ii(home, nominal_payload)``.
    design : ArmDesign or None
        The design knobs; None: the case's (:meth:`ArmCase.default_design`).

    Returns
    -------
    ArmController
    """
    if design is None:
        design = case.default_design()
    use = _arm_use(name)
    laws = use.joint_laws(_inertias(arm, case), arm.torque_limit, design)
    structure = Structure[use.structure.upper()]
    if structure is Structure.DECENTRALISED:
        return ArmController(laws)
    if use.adaptation is not None:  # adaptive computed torque: the arm's adaptation law, its model the estimate's
        return ArmController(laws, structure, None, use.adaptation(arm, case.home, _inertias(arm, case), design))
    return ArmController(laws, structure, case.nominal_payload if use.nominal_model else None)


def _case(name: str) -> ArmCase:
    return arm_case(name)


def is_arm(name) -> bool:
    """Whether ``name`` is an arm scenario: a name of :data:`CASES` or an arm scenario file
    (:mod:`payloadctl.arms.cycle_file`)."""
    return name in CASES or is_arm_file(name)


def arm_case(name: str) -> ArmCase:
    """The arm scenario family ``name``: one of :data:`CASES`, or an arm scenario file of one's own.

    Parameters
    ----------
    name : str
        A name of :data:`CASES`, or a ``.toml`` file with ``[arm]`` and ``[cycle]`` tables
        (:mod:`payloadctl.arms.cycle_file`: a URDF, its tool link and a pick-and-place cycle). Without a
        ``bandwidth``, the controllers' design knobs come from the arm (:func:`~payloadctl.arms.design_for_arm`).

    Returns
    -------
    ArmCase

    Raises
    ------
    ValueError
        For an unknown name or a bad file (one line naming the key).
    """
    if name in CASES:
        return CASES[name]
    if is_arm_file(name):
        return _file_case(str(Path(name).resolve()))
    raise ValueError(
        f"scenario={name!r} is not an arm scenario; allowed: {', '.join(CASES)}, or an arm scenario file (.toml "
        "with [arm] and [cycle])"
    )


@functools.lru_cache(maxsize=32)
def _file_case(path: str) -> ArmCase:
    return ArmCase(**case_fields(path))


def _cycle(case: ArmCase, pick, place, mass) -> tuple[tuple, Schedule]:
    t_pick, t_attach, t_place, t_release, t_return = case.times
    n = len(case.home)
    setpoints = tuple(
        Schedule((0.0, t_pick, t_place, t_return), (case.home[j], pick[j], place[j], case.home[j])) for j in range(n)
    )
    return setpoints, Schedule((0.0, t_attach, t_release), (0.0, float(mass), 0.0))


def arm_scenario(name: str, controller: str = "smc", mass: float | None = None) -> ArmScenario:
    """The nominal cycle of an arm scenario under one of its controllers.

    Parameters
    ----------
    name : str
        ``two_link_payload`` or ``six_joint_payload``.
    controller : str
        One of :data:`ARM_CONTROLLERS`.
    mass : float or None
        The load, kg (None: the scenario's, 2 kg).

    Returns
    -------
    ArmScenario
    """
    case = _case(name)
    arm = case.arm()
    m = case.mass if mass is None else v.nonnegative("mass", mass, "kg")
    setpoints, payload = _cycle(case, case.pick, case.place, m)
    return ArmScenario(
        arm=arm, controller=arm_controller(controller, arm, case), setpoints=setpoints, payload=payload,
        duration=case.duration, name=case.name,
    )  # fmt: skip


def random_arm_scenarios(name: str, controller: str, runs: int, seed: int = 0) -> list[ArmScenario]:
    """Random cycles of an arm scenario: the load uniform in the case's range (kg), the pick and place poses
    uniform within ``pose_spread`` (rad) of the nominal ones.

    Parameters
    ----------
    name : str
        ``two_link_payload`` or ``six_joint_payload``.
    controller : str
        One of :data:`ARM_CONTROLLERS`; the draws do not depend on it (common random numbers).
    runs : int
        Number of cycles, >= 1.
    seed : int
        Seed of the draws, >= 0.

    Returns
    -------
    list of ArmScenario
    """
    case = _case(name)
    runs = v.positive_int("runs", runs)
    arm = case.arm()
    ctrl = arm_controller(controller, arm, case)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"seed={seed!r} is not allowed; allowed: an integer >= 0")
    rng = np.random.default_rng(int(seed))
    n = len(case.home)
    masses = rng.uniform(*case.mass_range, size=runs)
    picks = np.array(case.pick) + rng.uniform(-case.pose_spread, case.pose_spread, size=(runs, n))
    places = np.array(case.place) + rng.uniform(-case.pose_spread, case.pose_spread, size=(runs, n))
    out = []
    for i in range(runs):
        setpoints, payload = _cycle(case, picks[i], places[i], masses[i])
        out.append(
            ArmScenario(
                arm=arm,
                controller=ctrl,
                setpoints=setpoints,
                payload=payload,
                duration=case.duration,
                name=case.name,
            )
        )
    return out


def feasible(scenario: ArmScenario) -> bool:
    """Whether the arm can hold the scenario's loads at rest at its set-points: ``|g_j(q, m)| <=`` the torque limit
    of every joint, at each set-point pose with the largest load held while the set-point is that pose (a necessary
    condition, static, decided from the scenario alone: the same for every law)."""
    arm = scenario.arm
    times = sorted({t for s in scenario.setpoints for t in s.times if t < scenario.duration})
    pay = scenario.payload
    for t, t_next in zip(times, [*times[1:], scenario.duration], strict=True):
        q = np.array([s(t).item() for s in scenario.setpoints])
        # the payloads in force on [t, t_next): the one at t and every later switch before t_next
        held = [pay(t).item()] + [m for tm, m in zip(pay.times, pay.values, strict=True) if t < tm < t_next]
        if not np.all(np.abs(arm.bias(q, np.zeros(arm.dof), max(held))) <= arm.torque_limit):
            return False
    return True


class JointSum:
    """An :class:`ArmBatchResult` seen as one-joint results for the league table: each metric summed over the
    joints (rad, N^2 m^2 s, N m), max|e| the largest joint's (rad) and ``input_limit_share`` the joint's that sits
    at its torque limit most (0 to 1)."""

    def __init__(self, result: ArmBatchResult) -> None:
        self.result = result

    def __len__(self) -> int:
        return len(self.result.status)

    @property
    def ok(self) -> np.ndarray:
        return self.result.ok

    @property
    def status(self) -> np.ndarray:
        return self.result.status

    def column(self, name: str) -> np.ndarray:
        x = self.result.column(name)
        return x.max(axis=1) if name.startswith("max_abs") or name == "input_limit_share" else x.sum(axis=1)


def compare_arms(
    name: str, controllers=ARM_CONTROLLERS, runs: int = 200, seed: int = 0, threads=None, designs=None, sources=None
):
    """The league table of arm controllers on the same random cycles.

    Parameters
    ----------
    name : str
        ``two_link_payload`` or ``six_joint_payload``.
    controllers : sequence of str
        Names of :data:`ARM_CONTROLLERS`.
    runs : int
        Random cycles (:func:`random_arm_scenarios`), the same for every controller.
    seed : int
        Seed of the draws.
    threads : int or None
        Worker threads.
    designs : dict or None
        Controller name -> :class:`~payloadctl.arms.ArmDesign` (tuned knobs); the shipped design otherwise.
    sources : dict or None
        Controller name -> where its gains come from, for the ``gains`` column (default "shipped", "from the arm"
        for an arm scenario file).

    Returns
    -------
    payloadctl.tuning.League
        Rows ranked by the IAE summed over the joints (rad) plus the penalty per failed feasible run, each with
        ``tool_mean_error_median`` (m); ``tables`` hold each law's tool errors per run (m).
    """
    from ..tuning.compare import League, league_rows

    controllers = tuple(controllers)
    for c in controllers:
        if c not in ARM_CONTROLLERS:
            raise ValueError(f"controller={c!r} is not known for arms; allowed: {', '.join(ARM_CONTROLLERS)}")
    results, tables = {}, {}
    designs, sources = designs or {}, sources or {}
    case = _case(name)
    draws = random_arm_scenarios(name, controllers[0], runs, seed)  # the same cycles for every controller
    feas = np.array([feasible(s) for s in draws])
    for c in controllers:
        ctrl = arm_controller(c, draws[0].arm, case, designs.get(c))
        scen = [dataclasses.replace(s, controller=ctrl) for s in draws]
        res, _ = run_arm_batch(scen, threads=threads)
        results[c] = JointSum(res)
        tables[c] = {"tool_max_error": res.tool_max_error, "tool_mean_error": res.tool_mean_error}
    default = "shipped" if name in CASES else "from the arm"  # a file's design: design_for_arm or its bandwidth
    rows = league_rows(results, feas, gains={c: sources.get(c, default) for c in controllers})
    for r in rows:
        t = tables[r["controller"]]["tool_mean_error"]
        r["tool_mean_error_median"] = float(np.nanmedian(t)) if np.isfinite(t).any() else math.nan
    return League(rows=rows, tables=tables, objective="iae", runs=runs, seed=seed)
