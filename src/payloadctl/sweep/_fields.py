"""What a sweep may set: the keys of :func:`payloadctl.registry.settable_keys` plus the Monte Carlo distributions.

Sections of a sweep file map onto the registry's keys: ``[scenario] duration`` is ``duration``, ``[plant] x`` is
``plant.x``, ``[controller] x`` is ``<controller>.x`` (``smc.gain``), and ``[random]`` holds the fields of
:class:`payloadctl.montecarlo.RandomSpec`. A TOML value is coerced by the key's kind (float, int, bool, switching
name, list of numbers, list of names); anything else is refused with one line naming the key and what is allowed.
"""

from __future__ import annotations

import dataclasses
import math

from .. import registry

SECTIONS = ("scenario", "plant", "controller", "random")


def registry_key(section: str, field: str, controller: str) -> str:
    """The registry's key of a sweep setting (``("controller", "gain")`` -> ``"smc.gain"``)."""
    return {"scenario": field, "plant": f"plant.{field}", "controller": f"{controller}.{field}"}[section]


def section_kinds(scenario, controller: str) -> dict[str, dict[str, str]]:
    """``{section: {field: kind}}`` of everything a sweep of ``scenario`` with ``controller`` may set."""
    out: dict[str, dict[str, str]] = {s: {} for s in SECTIONS}
    if _is_arm(scenario):  # an arm scenario: its controller's design knobs (payloadctl.arms.ArmDesign), floats
        out["controller"] = {f.name: "float" for f in dataclasses.fields(scenario.controller(controller))}
        return out
    for key, kind in registry.settable_keys(scenario).items():
        prefix, dot, field = key.partition(".")
        if not dot:
            out["scenario"][key] = kind
        elif prefix == "plant":
            out["plant"][field] = kind
        elif prefix == controller:
            out["controller"][field] = kind
    for f in dataclasses.fields(_random_spec()):
        value = getattr(_random_spec(), f.name)
        out["random"][f.name] = "names" if isinstance(value, tuple) else "float"
    return out


def _is_arm(scenario) -> bool:
    from ..arms.tuning import ArmFamily

    return isinstance(scenario, ArmFamily)


def _random_spec():
    from ..montecarlo import RandomSpec

    return RandomSpec()


def scalar(kind: str) -> bool:
    """Whether a setting of this kind can be an axis of a sweep."""
    return kind in ("bool", "switching", "int", "float")


def type_name(x) -> str:
    """TOML's name of the type of a parsed value."""
    return {bool: "boolean", int: "integer", float: "float", str: "string", list: "array", dict: "table"}.get(
        type(x), type(x).__name__
    )


def show(x) -> str:
    """``repr`` of a value, cut to one short line."""
    s = " ".join(repr(x).split())
    return s if len(s) <= 60 else s[:57] + "..."


def _number(x) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


def coerce(key: str, kind: str, x):
    """The TOML value ``x`` of setting ``key`` as the setting's type, or ValueError naming what is allowed."""
    if kind == "bool" and isinstance(x, bool):
        return x
    if kind == "switching" and isinstance(x, str) and x in registry.SWITCHING:
        return registry.SWITCHING[x]
    if kind == "int" and isinstance(x, int) and not isinstance(x, bool):
        return x
    if kind == "float" and _number(x):
        return float(x)
    if kind == "floats" and isinstance(x, list) and x and all(_number(e) for e in x):
        return tuple(float(e) for e in x)
    if kind == "names" and isinstance(x, list) and all(isinstance(e, str) for e in x):
        return tuple(x)
    allowed = {
        "bool": "true or false",
        "switching": "one of " + ", ".join(map(repr, registry.SWITCHING)),
        "int": "an integer",
        "float": "a finite number",
        "floats": "a non-empty array of finite numbers",
        "names": "an array of strings",
    }[kind]
    raise ValueError(f"{key}={show(x)} ({type_name(x)}) is not allowed; allowed: {allowed}")


def check_scenario_value(key: str, field: str, x):
    """Range check of a scenario setting ``field`` given at ``key``; returns ``x``."""
    _, ok, allowed = registry.SCENARIO_KEYS[field]
    if not ok(x):
        raise ValueError(f"{key}={show(x)} is not allowed; allowed: {allowed}")
    return x


def to_json(x):
    """A coerced value as plain JSON data (switching functions by their registry name)."""
    for name, member in registry.SWITCHING.items():
        if x is member:
            return name
    if isinstance(x, tuple):
        return [to_json(e) for e in x]
    return x
