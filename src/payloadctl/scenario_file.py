"""A scenario file: a one-joint scenario of one's own in TOML, checked into plain values and schedules.

:func:`read` checks a document and returns its settings, every name still a string; the strings (the plant's import
path, its functions, the laws, switching functions) become objects in :func:`payloadctl.registry.scenario_from_file`.
The format, all values in SI units::

    name = "dc_motor_joint"            # default: the file's stem
    description = "geared DC-motor joint"
    duration = 20.0                    # s; also sample_time, substeps, prefilter_frequency, quantization, seed
    x0 = [0.0, 0.0]                    # initial state; noise_std likewise, one number per state component
    laws = ["smc", "afc", "pid"]       # default: every law with a default for the plant

    [plant]
    object = "dc_motor_joint.py:plant" # a registry plant name (servo, input_affine, ...), package.module:name or
                                       # path/file.py:name (relative to this file); called with the other keys
    # f_function = "dc_motor_joint.py:drift"   (a string with a colon is an import path, resolved likewise)

    [payload]                          # kg; a number, or one of the forms below
    every = 5.0
    values = [0.0, 1.5, 0.5, 0.0]      # or times = [...] with values = [...], or pulse = [start, end, value]

    [setpoint]                         # rad; as [payload]; also [output_disturbance], [state_disturbance]
    every = 10.0
    values = [1.5708, 0.7854]

    [montecarlo]                       # payloadctl.scenarios.MonteCarloRanges; without it, montecarlo, compare,
    payload = [0.0, 1.5]               # tune and sweep refuse the scenario
    setpoint = [-1.5708, 1.5708]
    setpoint_interval = 10.0           # also payload_interval = [low, high], perturbed_parameters = [...]

    [gains.smc]                        # fields of a law's default instance, replaced
    gain = 2.5
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from .scenarios import MonteCarloRanges
from .schedules import Schedule

NUMBERS = {
    "duration": float, "sample_time": float, "substeps": int, "prefilter_frequency": float, "quantization": float,
    "seed": int,
}  # fmt: skip
"""Top-level numbers of a scenario file and their type."""

SIGNALS = ("payload", "setpoint", "output_disturbance", "state_disturbance")
"""Schedules of a scenario file: a number or a table (kg, rad, rad, rad/s^2)."""

KEYS = ("name", "description", "x0", "noise_std", "laws", "plant", "montecarlo", "gains", *NUMBERS, *SIGNALS)
"""Every top-level key a scenario file may have."""

_RANGES = ("payload", "setpoint", "perturbed_parameters", "payload_interval", "setpoint_interval")


def _where(path: Path, key: str) -> str:
    return f"{path.name}: {key}"


def _number(path: Path, key: str, x, kind=float):
    ok = isinstance(x, int | float) and not isinstance(x, bool) and (kind is float or isinstance(x, int))
    if not ok or (kind is float and not math.isfinite(x)):
        allowed = "an integer" if kind is int else "a finite number"
        raise ValueError(f"{_where(path, key)}={x!r} is not allowed; allowed: {allowed}")
    return kind(x)


def _numbers(path: Path, key: str, x) -> tuple:
    if not isinstance(x, list) or not x:
        raise ValueError(f"{_where(path, key)}={x!r} is not allowed; allowed: an array of finite numbers")
    return tuple(_number(path, f"{key}[{i}]", y) for i, y in enumerate(x))


def schedule(path: Path, key: str, x) -> Schedule:
    """A schedule from a number or a table ``{every, values}``, ``{times, values}`` or ``{pulse = [t0, t1, v]}``."""
    if not isinstance(x, dict):
        return Schedule.constant(_number(path, key, x))
    forms = {frozenset({"every", "values"}), frozenset({"times", "values"}), frozenset({"pulse"})}
    if frozenset(x) not in forms:
        raise ValueError(
            f"{_where(path, key)} has keys {sorted(x)}; allowed: a number, or a table of every and values, of times "
            "and values, or of pulse = [start, end, value]"
        )
    try:
        if "pulse" in x:
            start, end, value = _numbers(path, f"{key}.pulse", x["pulse"])
            return Schedule.pulse(start, end, value)
        values = _numbers(path, f"{key}.values", x["values"])
        if "every" in x:
            return Schedule.every(_number(path, f"{key}.every", x["every"]), values)
        return Schedule(_numbers(path, f"{key}.times", x["times"]), values)
    except ValueError as exc:
        if str(exc).startswith(path.name):
            raise
        raise ValueError(f"{_where(path, key)}: {exc}") from None


def _ranges(path: Path, x) -> MonteCarloRanges:
    if not isinstance(x, dict) or not {"payload", "setpoint"} <= set(x) or not set(x) <= set(_RANGES):
        raise ValueError(
            f"{_where(path, 'montecarlo')} is not allowed; allowed: a table of payload = [low, high] (kg), setpoint = "
            "[low, high] (rad), optional perturbed_parameters, payload_interval = [low, high] (s), setpoint_interval"
        )
    kw: dict = {}
    for k, y in x.items():
        if k == "perturbed_parameters":
            if not isinstance(y, list) or not all(isinstance(s, str) for s in y):
                raise ValueError(f"{_where(path, 'montecarlo.' + k)}={y!r} is not allowed; allowed: an array of names")
            kw[k] = tuple(y)
        elif k == "setpoint_interval":
            kw[k] = _number(path, f"montecarlo.{k}", y)
        else:
            kw[k] = _numbers(path, f"montecarlo.{k}", y)
    try:
        return MonteCarloRanges(**kw)
    except ValueError as exc:
        raise ValueError(f"{_where(path, 'montecarlo')}: {exc}") from None


def _table(path: Path, key: str, x) -> dict:
    if not isinstance(x, dict):
        raise ValueError(f"{_where(path, key)} is a {type(x).__name__}; allowed: a table")
    return x


def read(path) -> dict:
    """The checked settings of the scenario file at ``path``.

    Parameters
    ----------
    path : str or Path
        A ``.toml`` file in the format of this module's docstring.

    Returns
    -------
    dict
        ``name``, ``description``, the numbers of :data:`NUMBERS` given, ``x0`` and ``noise_std`` (tuples), the
        schedules of :data:`SIGNALS` given, ``ranges`` (a MonteCarloRanges or None), ``plant`` (its table: the
        ``object`` string and the keyword arguments, strings unresolved), ``laws`` (a tuple of names or None),
        ``gains`` (law -> field -> value) and ``folder`` (the file's folder, for relative import paths).

    Raises
    ------
    ValueError
        One line naming the file, the key, the value and what is allowed.
    """
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"scenario file {str(p)!r} does not exist; allowed: a readable .toml file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"scenario file {str(p)!r} is not valid TOML: {exc}") from None
    unknown = sorted(set(doc) - set(KEYS))
    if unknown:
        raise ValueError(f"{p.name}: key {unknown[0]!r} is not known; allowed: {', '.join(KEYS)}")
    if "plant" not in doc:
        raise ValueError(f"{p.name}: no [plant] table; allowed: [plant] with object = a plant name or import path")
    plant = dict(_table(p, "plant", doc["plant"]))
    if not isinstance(plant.get("object"), str):
        raise ValueError(f"{_where(p, 'plant.object')}={plant.get('object')!r} is not allowed; allowed: a string")
    out: dict = {"name": doc.get("name", p.stem), "description": doc.get("description", ""), "folder": p.parent}
    for key in ("name", "description"):
        if not isinstance(out[key], str):
            raise ValueError(f"{_where(p, key)}={out[key]!r} is not allowed; allowed: a string")
    out["plant"] = plant
    out.update({k: _number(p, k, doc[k], kind) for k, kind in NUMBERS.items() if k in doc})
    out.update({k: _numbers(p, k, doc[k]) for k in ("x0", "noise_std") if k in doc})
    out.update({k: schedule(p, k, doc[k]) for k in SIGNALS if k in doc})
    out["ranges"] = _ranges(p, doc["montecarlo"]) if "montecarlo" in doc else None
    laws = doc.get("laws")
    if laws is not None and (not isinstance(laws, list) or not laws or not all(isinstance(s, str) for s in laws)):
        raise ValueError(f"{_where(p, 'laws')}={laws!r} is not allowed; allowed: an array of law names")
    out["laws"] = None if laws is None else tuple(laws)
    gains = _table(p, "gains", doc.get("gains", {}))
    out["gains"] = {law: _table(p, f"gains.{law}", g) for law, g in gains.items()}
    return out
