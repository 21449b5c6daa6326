"""The one list of control laws: every table of laws in the package derives from :func:`all_laws`.

:data:`LAWS` holds the package's own :class:`~payloadctl.lawspec.LawSpec` objects, each declared in its law's
module; :func:`all_laws` adds those other distributions register under the entry-point group
:data:`ENTRY_POINT_GROUP` (``payloadctl.laws``), each entry point naming a spec object::

    [project.entry-points."payloadctl.laws"]
    my_pd = "my_package.my_pd:SPEC"

Derived from the list: ``payloadctl.registry.CONTROLLERS`` (the laws with a one-joint ``default``), the paper
scenarios' controllers (each law's ``default`` for the scenario's plant), ``payloadctl.tuning.SPACES``,
``payloadctl.arms.ARM_CONTROLLERS`` and ``ARM_SPACES`` (the laws with an ``arm`` use), and so the CLI's choices.
Behind a scenario's actuator, :func:`behind_actuator` sets the fields each law takes from it (its spec's
``actuated``: MPC's rate limit).

A name is one law: a one-joint law and an arm controller of one name are one spec (``pid``, ``smc``, ``afc``,
``ct_oracle`` and ``ct_nominal`` have both forms); ``pd_gravity`` and ``adaptive_ct`` are arm controllers only
(their specs have no ``default``). Two specs of one name are refused (ValueError naming both), here at import for
the package's own and in :func:`all_laws` for an entry point's.
"""

from __future__ import annotations

import dataclasses
import functools
from importlib import metadata
from typing import Any

from .actuation import Actuator
from .controllers import (
    adaptive_ct,
    adaptive_fuzzy,
    adaptive_gain_smc,
    computed_torque,
    dual,
    mpc,
    payload_estimation,
    pid,
    policy,
    robust_fuzzy,
    sliding_mode,
    super_twisting,
)
from .lawspec import LawSpec

LAWS: tuple[LawSpec, ...] = (
    sliding_mode.SPEC,
    adaptive_fuzzy.SPEC,
    pid.SPEC,
    computed_torque.ORACLE_SPEC,
    computed_torque.NOMINAL_SPEC,
    super_twisting.SPEC,
    adaptive_gain_smc.SPEC,
    robust_fuzzy.SPEC,
    payload_estimation.SPEC,
    pid.PD_GRAVITY,
    policy.SPEC,
    mpc.SPEC,
    adaptive_ct.SPEC,
    dual.SPEC,
)
"""The package's laws, in the order of every table derived from them (the paper's two first)."""

ENTRY_POINT_GROUP = "payloadctl.laws"
"""The entry-point group under which another distribution registers a law (its value ``module:SPEC``)."""


def check_names(specs, origins=None) -> None:
    """Refuse two laws of one name.

    Parameters
    ----------
    specs : sequence of LawSpec
    origins : sequence of str or None
        Where each spec comes from, for the message (default: its module).

    Raises
    ------
    ValueError
        One line naming the name and both origins.
    """
    origins = origins or [s.cls.__module__ for s in specs]
    seen: dict[str, str] = {}
    for spec, origin in zip(specs, origins, strict=True):
        if spec.name in seen:
            raise ValueError(
                f"law name {spec.name!r} of {origin} is already taken by {seen[spec.name]}; allowed: a name of "
                "its own (a one-joint law and an arm controller of one name are one LawSpec)"
            )
        seen[spec.name] = origin


check_names(LAWS)


def _load(ep) -> LawSpec:
    where = f"entry point {ep.name!r} = {ep.value!r} (group {ENTRY_POINT_GROUP!r})"
    try:
        spec = ep.load()
    except Exception as exc:  # a third party's import error of any kind: one line naming the entry point
        raise ValueError(f"{where} failed to load: {type(exc).__name__}: {exc}") from None
    if not isinstance(spec, LawSpec):
        raise ValueError(f"{where} is a {type(spec).__name__}; allowed: a payloadctl.lawspec.LawSpec")
    if spec.name != ep.name:
        raise ValueError(f"{where} declares law {spec.name!r}; allowed: the entry point's own name")
    return spec


@functools.cache
def all_laws() -> tuple[LawSpec, ...]:
    """:data:`LAWS` and the laws of the ``payloadctl.laws`` entry points (sorted by name), loaded once.

    Returns
    -------
    tuple of LawSpec

    Raises
    ------
    ValueError
        One line naming an entry point that fails to import, is not a LawSpec, declares another name than its
        own, or takes a name already taken.
    """
    eps = sorted(metadata.entry_points(group=ENTRY_POINT_GROUP), key=lambda ep: ep.name)
    extra = [_load(ep) for ep in eps]
    origins = [s.cls.__module__ for s in LAWS] + [f"entry point {ep.name!r} = {ep.value!r}" for ep in eps]
    check_names([*LAWS, *extra], origins)
    return (*LAWS, *extra)


def law(name: str) -> LawSpec:
    """The spec of law ``name``.

    Parameters
    ----------
    name : str

    Returns
    -------
    LawSpec

    Raises
    ------
    ValueError
        For an unknown name (the message lists the known ones).
    """
    for spec in all_laws():
        if spec.name == name:
            return spec
    raise ValueError(f"law={name!r} is not known; allowed: {', '.join(s.name for s in all_laws())}")


def one_joint() -> tuple[LawSpec, ...]:
    """The laws with a one-joint form (a ``default``), in list order.

    Returns
    -------
    tuple of LawSpec
    """
    return tuple(s for s in all_laws() if s.default is not None)


def arm_laws() -> tuple[LawSpec, ...]:
    """The laws that run on an arm (an ``arm`` use), in list order.

    Returns
    -------
    tuple of LawSpec
    """
    return tuple(s for s in all_laws() if s.arm is not None)


def controllers_for(plant) -> tuple:
    """``(name, instance)`` of every one-joint law with a default for ``plant``: a scenario's controllers.

    A law whose default the plant contradicts (:func:`refused`) is left out; the paper's plants have every law.

    Parameters
    ----------
    plant : plant object

    Returns
    -------
    tuple of (str, controller)
    """
    return tuple((name, c) for name, c in defaults(plant).items() if not isinstance(c, str))


def behind_actuator(controllers, actuator, previous=None) -> tuple:
    """A scenario's controllers behind ``actuator``: each field a law takes from the actuator (its spec's
    ``actuated``) follows it, unless the field was set to another value than ``previous`` gave it (an explicit
    value wins).

    Parameters
    ----------
    controllers : tuple of (str, controller)
        A scenario's controllers; one of a name that is no law's, or not of its law's class, is left as it is.
    actuator : Actuator or None
        The scenario's new actuator (None: the ideal one).
    previous : Actuator or None
        The actuator the controllers were behind so far (None: the ideal one, as :func:`controllers_for` builds
        them).

    Returns
    -------
    tuple of (str, controller)
        In the order given; the ideal actuator leaves every default as :func:`controllers_for` gives it (``mpc``:
        ``rate_limit = inf``).
    """
    new = Actuator() if actuator is None else actuator
    old = Actuator() if previous is None else previous
    specs = {s.name: s for s in all_laws()}
    out: list[tuple[str, Any]] = []
    for name, c in controllers:
        spec = specs.get(name)
        fields = None if spec is None or not isinstance(c, spec.cls) else spec.actuated
        if fields is not None:
            before, after = fields(old), fields(new)
            changes = {k: x for k, x in after.items() if getattr(c, k) == before[k] and x != before[k]}
            c = dataclasses.replace(c, **changes) if changes else c
        out.append((name, c))
    return tuple(out)


def defaults(plant) -> dict:
    """Every one-joint law's default instance for ``plant``, or the reason it has none (a string).

    Parameters
    ----------
    plant : plant object

    Returns
    -------
    dict[str, controller or str]
        In list order; a string for a law that refuses the plant (its assumption the plant contradicts: the sign
        of g, the order, a range the plant does not state) or has no default for it.
    """
    out: dict = {}
    for spec in one_joint():
        try:
            c = spec.instance(plant)
        except ValueError as exc:
            out[spec.name] = str(exc)
            continue
        out[spec.name] = f"law {spec.name!r} has no default for {type(plant).__name__}" if c is None else c
    return out


def refused(plant) -> dict[str, str]:
    """Law -> why it has no default for ``plant`` (empty for the paper's plants).

    Parameters
    ----------
    plant : plant object

    Returns
    -------
    dict[str, str]
    """
    return {name: c for name, c in defaults(plant).items() if isinstance(c, str)}
