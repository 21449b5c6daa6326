"""``--set KEY=VALUE`` overrides of a scenario (the registry's part for them; :mod:`payloadctl.registry` re-exports
it)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable

from .. import scenarios as sc
from ..actuation import Actuator, Sensor
from ..controllers import AdaptiveFuzzy, Switching
from ..laws import behind_actuator

SWITCHING: dict[str, Switching] = {"sgn": Switching.SIGN, "sat": Switching.SATURATION, "tanh": Switching.TANH}
"""Switching-function name -> :class:`~payloadctl.controllers.Switching`."""


# ---------------------------------------------------------------------------------------------- --set overrides
def _float(text: str) -> float:
    v = float(text)
    if not math.isfinite(v):
        raise ValueError
    return v


def _int(text: str) -> int:
    return int(text)


def _bool(text: str) -> bool:
    low = text.strip().lower()
    if low in ("1", "true", "yes", "on"):
        return True
    if low in ("0", "false", "no", "off"):
        return False
    raise ValueError


def _floats(text: str) -> tuple[float, ...]:
    return tuple(_float(p) for p in text.split(","))


def _switch(text: str) -> Switching:
    return SWITCHING[text]


# kind of value -> (parser, what a valid value looks like)
_PARSERS: dict[str, tuple[Callable, str]] = {
    "float": (_float, "a finite number"),
    "int": (_int, "an integer"),
    "bool": (_bool, "true or false"),
    "floats": (_floats, "comma-separated finite numbers"),
    "switching": (_switch, " or ".join(SWITCHING)),
}

# scenario-level keys: kind, check of the parsed value, allowed range as text
SCENARIO_KEYS: dict[str, tuple[str, Callable, str]] = {
    "duration": ("float", lambda v: v > 0, "a number > 0 (s), a whole number of sample_time"),
    "sample_time": ("float", lambda v: v > 0, "a number > 0 (s) dividing duration"),
    "substeps": ("int", lambda v: v >= 1, "an integer >= 1"),
    "seed": ("int", lambda v: 0 <= v < 2**32, "an integer in [0, 2**32)"),
    "quantization": ("float", lambda v: v >= 0, "a number >= 0 (rad, 0 = none)"),
    "prefilter_frequency": ("float", lambda v: v >= 0, "a number >= 0 (rad/s, 0 = no prefilter)"),
    "noise_std": ("floats", lambda v: all(x >= 0 for x in v), "one number >= 0 per state component"),
}

_SKIP_FIELDS = {"order", "nominal_plant", "basis", "lyapunov_q", "p_n", "kind", "payload_known"}


def _field_kind(value) -> str | None:
    if isinstance(value, Switching):
        return "switching"
    if isinstance(value, bool):
        return "bool"
    if isinstance(value, int):
        return "int"
    if isinstance(value, float):
        return "float"
    if isinstance(value, tuple) and value and all(isinstance(x, int | float) for x in value):
        return "floats"
    return None


def _object_keys(prefix: str, obj) -> dict[str, str]:
    keys = {}
    for f in dataclasses.fields(obj):
        if f.init and f.name not in _SKIP_FIELDS:
            value = getattr(obj, f.name)  # an optional float left unset (computed torque's bandwidth) is a float
            kind = "float" if value is None and f.type == "float | None" else _field_kind(value)
            if kind is not None:
                keys[f"{prefix}.{f.name}"] = kind
    if isinstance(obj, AdaptiveFuzzy):
        keys[f"{prefix}.normalised"] = "bool"  # the basis' normalisation
    return keys


def settable_keys(scen: sc.Scenario) -> dict[str, str]:
    """Every ``--set`` key ``scen`` accepts, mapped to its kind (``float``, ``int``, ``bool``, ``floats``, ...)."""
    keys = {k: kind for k, (kind, _, _) in SCENARIO_KEYS.items()}
    keys.update(_object_keys("plant", scen.plant))
    keys.update(_object_keys("actuator", scen.actuator or Actuator()))  # the ideal blocks when the scenario has none
    keys.update(_object_keys("sensor", scen.sensor or Sensor()))
    for name, controller in scen.controllers:
        keys.update(_object_keys(name, controller))
    return keys


def _allowed(message: str) -> str:
    """The 'allowed: ...' part of a core error message (or all of it)."""
    return message.split("allowed:", 1)[1].strip() if "allowed:" in message else message


def resolve_set(scen: sc.Scenario, assignment: str) -> sc.Scenario:
    """Apply one override ``"KEY=VALUE"`` to a scenario and return the changed copy.

    Parameters
    ----------
    scen : Scenario
    assignment : str
        ``KEY=VALUE`` with KEY one of :func:`settable_keys` (e.g. ``smc.gain=8``, ``duration=20``,
        ``smc.switching=sgn``, ``afc.feedback=15,50``); values in the field's SI unit.

    Returns
    -------
    Scenario
        A copy; ``scen`` is unchanged.

    Raises
    ------
    ValueError
        For a malformed assignment, an unknown key (the message lists the valid keys) or a bad value (the
        message names the key, the value and the allowed range).
    """
    key, sep, text = assignment.partition("=")
    key, text = key.strip(), text.strip()
    if not sep or not key:
        raise ValueError(f"--set {assignment!r} is not allowed; allowed: KEY=VALUE")
    keys = settable_keys(scen)
    if key not in keys:
        raise ValueError(f"--set key {key!r} is not known for scenario {scen.name!r}; allowed: {', '.join(keys)}")
    kind = keys[key]
    parse, shape = _PARSERS[kind]
    range_text = SCENARIO_KEYS[key][2] if key in SCENARIO_KEYS else shape
    try:
        value = parse(text)
    except (ValueError, KeyError):
        raise ValueError(f"{key}={text!r} is not allowed; allowed: {range_text}") from None
    try:
        out = apply(scen, key, value)
    except ValueError as exc:
        raise ValueError(f"{key}={text!r} is not allowed; allowed: {_allowed(str(exc))}") from None
    return out


def apply(scen: sc.Scenario, key: str, value) -> sc.Scenario:
    """Set ``key`` (a :func:`settable_keys` key, value already of its kind) on a copy of ``scen``.

    Used by :func:`resolve_set` (text from the command line) and by sweeps (typed TOML values); raises
    ValueError for a value out of range.
    """
    if key in SCENARIO_KEYS:
        _, ok, range_text = SCENARIO_KEYS[key]
        if key == "noise_std" and len(value) == 1:
            value = value * len(scen.x0)
        if key == "noise_std" and len(value) != len(scen.x0):
            raise ValueError(f"allowed: {len(scen.x0)} numbers >= 0 (one per state component)")
        if not ok(value):
            raise ValueError(f"allowed: {range_text}")
        out = dataclasses.replace(scen, **{key: value})
        n = out.duration / out.sample_time
        if key in ("duration", "sample_time") and (round(n) < 1 or abs(round(n) - n) > 1e-9 * n):
            raise ValueError(f"allowed: {range_text}")
        return out
    prefix, name = key.split(".", 1)
    if prefix == "plant":
        return dataclasses.replace(scen, plant=dataclasses.replace(scen.plant, **{name: value}))
    if prefix == "actuator":  # the laws' fields that follow the actuator follow it, unless set to another value
        actuator = dataclasses.replace(scen.actuator or Actuator(), **{name: value})
        controllers = behind_actuator(scen.controllers, actuator, scen.actuator)
        return dataclasses.replace(scen, actuator=actuator, controllers=controllers)
    if prefix == "sensor":
        return dataclasses.replace(scen, sensor=dataclasses.replace(scen.sensor or Sensor(), **{name: value}))
    controller = scen.controller(prefix)
    if name == "normalised":
        changed = dataclasses.replace(controller, basis=dataclasses.replace(controller.basis, normalised=value))
    else:
        changed = dataclasses.replace(controller, **{name: value})
    return scen.with_controller(prefix, changed)


def resolve_sets(scen: sc.Scenario, assignments) -> sc.Scenario:
    """Apply several ``KEY=VALUE`` overrides in order (see :func:`resolve_set`)."""
    for a in assignments:
        scen = resolve_set(scen, a)
    return scen
