"""The one place where strings become objects: scenario, plant, controller and switching-function names.

Used at the command-line and configuration edge (``payloadctl simulate``, Monte Carlo, sweeps); the library
itself takes objects. Every lookup raises ``ValueError`` naming the bad name and the valid ones.

========================  ==============================================================================
table                     maps
========================  ==============================================================================
:data:`SCENARIOS`         scenario name -> factory ``() -> Scenario`` (``paper_va``, ``paper_vb``, ...)
:data:`PLANTS`            plant name -> plant class (``arm``, ``arm_full``, ``servo``, ``input_affine``)
:data:`CONTROLLERS`       controller short name -> controller class (``smc``, ``afc``, ``pid``, ...)
:data:`SWITCHING`         switching-function name -> :class:`~payloadctl.controllers.Switching`
========================  ==============================================================================

:func:`resolve_set` applies one ``--set KEY=VALUE`` override to a scenario; :func:`settable_keys` lists the
keys a scenario accepts. Keys are a scenario field (``duration``, ``sample_time``, ``substeps``, ``seed``,
``quantization``, ``prefilter_frequency``, ``noise_std``), or ``plant.<field>``, ``smc.<field>``,
``afc.<field>`` for a numeric, boolean or switching field of the plant or a controller
(``plant.spring_constant``, ``smc.gain``, ``smc.boundary_layer``, ``smc.switching``,
``afc.learning_rate_f``, ``afc.feedback``, ``afc.normalised``, ...). ``plant.<field>`` changes the true
plant only: a controller's nominal model stays as it was (that is a model mismatch, on purpose).

A scenario of one's own goes wherever a scenario name goes (:func:`scenario`): ``package.module:factory``,
``path/file.py:factory`` or a scenario file ``path/file.toml`` (:mod:`payloadctl.scenario_file`, read by
:func:`scenario_from_file`); :func:`import_object` turns such an import path into its object.
"""

from __future__ import annotations

from collections.abc import Callable

from .. import scenarios as sc
from ..arms import ARM_MODELS
from ..controllers import Switching
from ..laws import one_joint
from ..plants import DCServo, DelftArm, DelftArmFull, InputAffinePlant
from . import _user
from ._sets import SCENARIO_KEYS as SCENARIO_KEYS
from ._sets import SWITCHING as SWITCHING
from ._sets import apply as apply
from ._sets import resolve_set as resolve_set
from ._sets import resolve_sets as resolve_sets
from ._sets import settable_keys as settable_keys
from ._user import import_object as import_object

SCENARIOS: dict[str, Callable[[], sc.Scenario]] = {
    "paper_va": sc.paper_va,
    "paper_va_sgn": sc.paper_va_sgn,
    "paper_va_unnormalised": sc.paper_va_unnormalised,
    "paper_vb": sc.paper_vb,
    "paper_vb_s15": sc.paper_vb_s15,
    "paper_vb_pn_from_q": sc.paper_vb_pn_from_q,
    "paper_vb_experiment": sc.paper_vb_experiment,
    "paper_va_actuated": sc.paper_va_actuated,
    "paper_vb_actuated": sc.paper_vb_actuated,
    "paper_va_dual": sc.paper_va_dual,
}
"""Scenario name -> factory returning a fresh :class:`~payloadctl.scenarios.Scenario`."""

PLANTS: dict[str, type] = {
    "arm": DelftArm,
    "arm_full": DelftArmFull,
    "servo": DCServo,
    "input_affine": InputAffinePlant,
}
"""Plant name -> plant class."""

CONTROLLERS: dict[str, type] = {spec.name: spec.cls for spec in one_joint()}
"""Controller short name -> controller class: every law of :func:`payloadctl.laws.all_laws` with a one-joint form
(``ct_oracle`` and ``ct_nominal`` are both ``ComputedTorque``, ``payload_known`` True and False)."""


def _lookup(kind: str, name: str, table: dict):
    if name not in table:
        raise ValueError(f"{kind}={name!r} is not known; allowed: {', '.join(table)}")
    return table[name]


def scenario(name: str) -> sc.Scenario:
    """A fresh one-joint scenario: by name (see :data:`SCENARIOS`), from a factory of one's own or from a file.

    Parameters
    ----------
    name : str
        A name of :data:`SCENARIOS`; ``package.module:factory`` or ``path/to/file.py:factory`` (a callable
        returning a :class:`~payloadctl.scenarios.Scenario`, or a Scenario object), the file relative to the
        working folder; or a scenario file ``path/to/file.toml`` (:mod:`payloadctl.scenario_file`).

    Returns
    -------
    Scenario

    Raises
    ------
    ValueError
        One line naming what is wrong: an unknown name (the message lists the one-joint and the arm scenarios),
        a module or file that does not import, a missing factory, a factory returning something else.
    """
    if name in SCENARIOS:
        return SCENARIOS[name]()
    if name.endswith(".toml"):
        return scenario_from_file(name)
    if ":" in name:
        made = import_object(name, what="scenario")
        out = made() if callable(made) else made
        if not isinstance(out, sc.Scenario):
            raise ValueError(
                f"scenario={name!r} gives an object of type {type(out).__name__}; allowed: a factory returning a "
                "payloadctl.scenarios.Scenario"
            )
        return out
    from ..arms.scenarios import CASES

    raise ValueError(
        f"scenario={name!r} is not known; allowed: {', '.join(SCENARIOS)}; the arm scenarios {', '.join(CASES)}; "
        "package.module:factory, path/file.py:factory, or a scenario file path/file.toml"
    )


def is_reference(name: str) -> bool:
    """Whether ``name`` names a scenario of one's own (an import path or a ``.toml`` file), not a registered one.

    Parameters
    ----------
    name : str

    Returns
    -------
    bool
    """
    return isinstance(name, str) and (name.endswith(".toml") or ":" in name)


def scenario_from_file(path) -> sc.Scenario:
    """The scenario a scenario file describes (:mod:`payloadctl.scenario_file`), its strings made objects.

    Parameters
    ----------
    path : str or Path
        A ``.toml`` file; its import paths are relative to its folder.

    Returns
    -------
    Scenario

    Raises
    ------
    ValueError
        One line naming the file, the key and what is allowed (a law the plant contradicts: the reason).
    """
    return _user.scenario_from_file(path, PLANTS)


def plant_class(name: str) -> type:
    """A plant class by name (see :data:`PLANTS`)."""
    return _lookup("plant", name, PLANTS)


def controller_class(name: str) -> type:
    """A controller class by short name (see :data:`CONTROLLERS`)."""
    return _lookup("controller", name, CONTROLLERS)


def switching(name: str) -> Switching:
    """A switching function by name: ``sgn`` (eq. 24), ``sat`` (eq. 27) or ``tanh``."""
    return _lookup("switching", name, SWITCHING)


def _describe(fn) -> str:
    return (fn.__doc__ or "").strip().splitlines()[0].replace("``", "")


def descriptions() -> dict[str, dict[str, str]]:
    """One line per registered plant, controller and scenario (what ``payloadctl list`` prints)."""
    return {
        "plants": {k: _describe(c) for k, c in PLANTS.items()},
        "controllers": {k: _describe(c) for k, c in CONTROLLERS.items()},
        "scenarios": {**{k: f().description for k, f in SCENARIOS.items()}, **_arm_scenarios()},
        "arms": {k: _describe(f) for k, f in ARM_MODELS.items()},
    }


def _arm_scenarios() -> dict[str, str]:
    from ..arms.scenarios import ARM_CONTROLLERS, CASES

    out = {}
    for name, case in CASES.items():
        lo, hi = case.mass_range
        out[name] = (
            f"{case.arm().name} ({len(case.home)} joints): pick up {case.mass:g} kg at {case.times[1]:g} s, put it "
            f"down at {case.times[3]:g} s (Monte Carlo: {lo:g}-{hi:g} kg, poses +-{case.pose_spread:g} rad); "
            f"controllers {', '.join(ARM_CONTROLLERS)}"
        )
    return out
