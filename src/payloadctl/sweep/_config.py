"""The sweep description: frozen dataclasses, loaded from TOML (``tomllib``) and validated before anything runs.

A sweep file has a ``[sweep]`` table (scenario, controller, Monte Carlo size, seed, sampling, chunking), optional
fixed settings ``[scenario]``, ``[plant]``, ``[controller]``, ``[random]`` and the axes
``[axes.<section>.<field>]``, each with ``values = [...]`` or ``low``, ``high`` (and ``num`` on a grid) and
``scale = "linear" | "log"``. Nothing is evaluated: every value is a TOML literal coerced to its field's type.
"""

from __future__ import annotations

import hashlib
import json
import math
import tomllib
from dataclasses import dataclass
from pathlib import Path

from .. import registry
from . import _fields as fl

MAX_POINTS = 100_000  #: largest sweep one file may describe (split bigger studies into several sweeps)
SAMPLINGS = ("grid", "random")
SCALES = ("linear", "log")

_SWEEP_KEYS = (
    "name",
    "scenario",
    "controller",
    "runs",
    "seed",
    "chunk_size",
    "sampling",
    "samples",
    "common_random_numbers",
)
_AXIS_KEYS = ("values", "low", "high", "num", "scale")


@dataclass(frozen=True)
class Axis:
    """One swept setting.

    Parameters
    ----------
    key : str
        ``"<section>.<field>"`` with section ``scenario``, ``plant``, ``controller`` or ``random``.
    values : tuple
        Explicit values (a grid's ticks, or the choices of random sampling); empty when ``low``/``high`` are used.
    low, high : float or None
        Range of a numeric field, in the field's unit (e.g. ``controller.gain`` in m for the arm).
    num : int or None
        Grid ticks between ``low`` and ``high`` inclusive (grid sampling only).
    scale : {"linear", "log"}
        Spacing of the ticks, or the distribution of random samples (uniform or log-uniform).
    """

    key: str
    values: tuple = ()
    low: float | None = None
    high: float | None = None
    num: int | None = None
    scale: str = "linear"

    @property
    def section(self) -> str:
        return self.key.split(".", 1)[0]

    @property
    def field(self) -> str:
        return self.key.split(".", 1)[1]

    def ticks(self) -> tuple:
        """The grid values of this axis, in order."""
        if self.values:
            return self.values
        lo, hi, n = self.low, self.high, self.num
        assert lo is not None and hi is not None and n is not None, "a grid axis has values or low, high, num"
        if n == 1:
            return (lo,)
        if self.scale == "log":
            a, b = math.log(lo), math.log(hi)
            ticks = [math.exp(a + (b - a) * i / (n - 1)) for i in range(n)]
        else:
            ticks = [lo + (hi - lo) * i / (n - 1) for i in range(n)]
        return (lo,) + tuple(float(f"{x:.12g}") for x in ticks[1:-1]) + (hi,)  # 12 digits: 10.0, not 10.000000000000002

    def sample(self, rng):
        """One random value of this axis from the numpy Generator ``rng``."""
        if self.values:
            return self.values[int(rng.integers(len(self.values)))]
        assert self.low is not None and self.high is not None, "a random axis has values or low, high"
        if self.scale == "log":
            return float(math.exp(rng.uniform(math.log(self.low), math.log(self.high))))
        return float(rng.uniform(self.low, self.high))

    def to_dict(self) -> dict:
        d: dict = {"scale": self.scale}
        if self.values:
            d["values"] = fl.to_json(self.values)
        else:
            d.update(low=self.low, high=self.high)
            if self.num is not None:
                d["num"] = self.num
        return d


@dataclass(frozen=True)
class Sweep:
    """A validated sweep: every point is a Monte Carlo batch of ``runs`` runs of one scenario variant.

    Parameters
    ----------
    name : str
        Name of the sweep (used for the default output folder).
    scenario : str
        Base scenario by name ("paper_va", "paper_vb").
    controller : str
        Controller of the scenario ("smc", "afc").
    runs : int
        Monte Carlo runs per point.
    seed : int
        Root seed; point ``i``'s Monte Carlo seed and (for random sampling) its values derive from it and ``i``.
    chunk_size : int
        Points per chunk, the unit of distribution, storage and resumption.
    sampling : {"grid", "random"}
        Cartesian product of the axes' ticks (last axis fastest), or ``samples`` independent random points.
    samples : int or None
        Number of points of random sampling.
    common_random_numbers : bool
        Use the same Monte Carlo variations (payload schedules, ...) at every point, so that differences between
        points come from the swept settings only; otherwise each point has its own seed.
    settings : tuple of (str, value)
        Fixed ``("<section>.<field>", value)`` settings applied to every point before the axes.
    axes : tuple of Axis
    """

    name: str
    scenario: str
    controller: str
    runs: int
    seed: int
    chunk_size: int
    sampling: str
    samples: int | None
    common_random_numbers: bool
    settings: tuple
    axes: tuple

    @property
    def points(self) -> int:
        """Number of points."""
        if self.sampling == "random":
            assert self.samples is not None, "random sampling has samples"
            return self.samples
        return math.prod(len(a.ticks()) for a in self.axes)

    @property
    def chunks(self) -> int:
        """Number of chunks."""
        return -(-self.points // self.chunk_size)

    def chunk_points(self, chunk: int) -> range:
        """Point indices of chunk ``chunk``."""
        return range(chunk * self.chunk_size, min((chunk + 1) * self.chunk_size, self.points))

    def to_dict(self) -> dict:
        """The normalised configuration as JSON data (what identifies a sweep's results)."""
        return {
            "sweep": {
                "name": self.name,
                "scenario": self.scenario,
                "controller": self.controller,
                "runs": self.runs,
                "seed": self.seed,
                "chunk_size": self.chunk_size,
                "sampling": self.sampling,
                "samples": self.samples,
                "common_random_numbers": self.common_random_numbers,
            },
            "settings": {k: fl.to_json(x) for k, x in self.settings},
            "axes": {a.key: a.to_dict() for a in self.axes},
        }

    def fingerprint(self) -> str:
        """SHA-256 of the normalised configuration."""
        return hashlib.sha256(json.dumps(self.to_dict(), sort_keys=True).encode()).hexdigest()


def load_sweep(path: str | Path) -> Sweep:
    """Read and validate a sweep file; ValueError (one line naming the key) on any problem.

    Parameters
    ----------
    path : str or path
        A TOML sweep file (UTF-8); its stem is the sweep's name when ``[sweep] name`` is absent.

    Returns
    -------
    Sweep
        The validated sweep; every point has been built once, so a bad value fails here, not mid-run.
    """
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ValueError(f"cannot read sweep file {str(p)!r}: {exc.strerror or exc}") from None
    return load_sweep_text(data, default_name=p.stem, source=str(p))


def load_sweep_text(text: str | bytes, default_name: str = "sweep", source: str = "sweep file") -> Sweep:
    """Parse and validate a sweep given as TOML text.

    Parameters
    ----------
    text : str or bytes
        The TOML document (bytes are decoded as UTF-8).
    default_name : str
        Name of the sweep when ``[sweep] name`` is absent.
    source : str
        How error messages name the text (a file name).

    Returns
    -------
    Sweep
        The validated sweep.
    """
    if isinstance(text, bytes):
        try:
            text = text.decode("utf-8")
        except UnicodeDecodeError as exc:
            raise ValueError(f"{source} is not UTF-8 text (byte {exc.start}); allowed: a UTF-8 TOML file") from None
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        msg = " ".join(str(exc).split())
        raise ValueError(f"{source} is not valid TOML: {msg}") from None
    return parse_sweep(doc, default_name)


def _table(doc: dict, key: str, where: str) -> dict:
    t = doc.get(key, {})
    if not isinstance(t, dict):
        raise ValueError(f"{where}{key} must be a table ([{where}{key}]), not {fl.type_name(t)}")
    return t


def _unknown(table: dict, allowed, where: str) -> None:
    for k in table:
        if k not in allowed:
            raise ValueError(f"unknown key {where + str(k)!r}; allowed: {', '.join(allowed) or 'none'}")


def _int(key: str, x, lo: int, hi: int) -> int:
    if isinstance(x, bool) or not isinstance(x, int) or not lo <= x <= hi:
        raise ValueError(f"{key}={fl.show(x)} is not allowed; allowed: an integer in [{lo}, {hi}]")
    return x


def _str(key: str, x, allowed) -> str:
    if not isinstance(x, str) or x not in allowed:
        raise ValueError(f"{key}={fl.show(x)} is not allowed; allowed: {', '.join(map(repr, allowed))}")
    return x


def parse_sweep(doc: dict, default_name: str = "sweep") -> Sweep:
    """Validate a parsed TOML document into a :class:`Sweep` (and check every point can be built).

    Parameters
    ----------
    doc : dict
        The document as ``tomllib.loads`` returns it: tables ``sweep``, ``scenario``, ``plant``, ``controller``,
        ``random`` and ``axes``.
    default_name : str
        Name of the sweep when ``[sweep] name`` is absent.

    Returns
    -------
    Sweep
        The validated sweep.
    """
    from ._points import base_scenario, check_points, scenario_names

    _unknown(doc, ("sweep",) + fl.SECTIONS + ("axes",), "")
    head = _table(doc, "sweep", "")
    _unknown(head, _SWEEP_KEYS, "sweep.")
    fallback = "".join(c if c.isascii() and (c.isalnum() or c in "-_.") else "_" for c in default_name)
    name = head.get("name", fallback if fallback[:1].isalnum() else f"sweep_{fallback}")
    if not (isinstance(name, str) and name[:1].isascii() and name[:1].isalnum()) or not all(
        c.isascii() and (c.isalnum() or c in "-_.") for c in name
    ):
        raise ValueError(
            f"sweep.name={fl.show(name)} is not allowed; allowed: ASCII letters, digits, '-', '_', '.', "
            "starting with a letter or digit"
        )
    scenario = head.get("scenario", "paper_va")
    if not registry.is_reference(scenario):  # a scenario of one's own: checked when it is built, just below
        scenario = _str("sweep.scenario", scenario, scenario_names())
    controller = _str("sweep.controller", head.get("controller", "smc"), base_scenario(scenario).controller_names)
    kinds = fl.section_kinds(base_scenario(scenario), controller)
    runs = _int("sweep.runs", head.get("runs", 16), 1, 10**7)
    seed = _int("sweep.seed", head.get("seed", 0), 0, 2**63 - 1)
    chunk_size = _int("sweep.chunk_size", head.get("chunk_size", 1), 1, MAX_POINTS)
    sampling = _str("sweep.sampling", head.get("sampling", "grid"), SAMPLINGS)
    samples = head.get("samples")
    if sampling == "random":
        if samples is None:
            raise ValueError("sweep.samples is missing; allowed: an integer in [1, 100000] with sampling = 'random'")
        samples = _int("sweep.samples", samples, 1, MAX_POINTS)
    elif samples is not None:
        raise ValueError("sweep.samples is not allowed with sampling = 'grid'; allowed: only with 'random'")
    crn = head.get("common_random_numbers", False)
    if not isinstance(crn, bool):
        raise ValueError(f"sweep.common_random_numbers={fl.show(crn)} is not allowed; allowed: true or false")

    settings = []
    for section in fl.SECTIONS:
        table = _table(doc, section, "")
        _unknown(table, tuple(kinds[section]), f"{section}.")
        for field, x in table.items():
            key = f"{section}.{field}"
            settings.append((key, _value(key, f"{section}.{field}", kinds[section][field], x)))

    axes = []
    axes_doc = _table(doc, "axes", "")
    _unknown(axes_doc, fl.SECTIONS, "axes.")
    for section, table in axes_doc.items():
        table = _table(axes_doc, section, "axes.")
        allowed = tuple(f for f, k in kinds[section].items() if fl.scalar(k))
        _unknown(table, allowed, f"axes.{section}.")
        for field in table:
            spec = _table(table, field, f"axes.{section}.")
            axes.append(_axis(f"{section}.{field}", kinds[section][field], spec, sampling))
    if not axes:
        raise ValueError("axes is empty; allowed: at least one [axes.<section>.<field>] table")
    taken = {k for k, _ in settings}
    for a in axes:
        if a.key in taken:
            raise ValueError(f"axes.{a.key} is also a fixed setting [{a.section}] {a.field}; allowed: one of the two")
    sweep = Sweep(
        name=name,
        scenario=scenario,
        controller=controller,
        runs=runs,
        seed=seed,
        chunk_size=chunk_size,
        sampling=sampling,
        samples=samples,
        common_random_numbers=crn,
        settings=tuple(settings),
        axes=tuple(axes),
    )
    if sweep.points > MAX_POINTS:
        raise ValueError(f"axes: the grid has {sweep.points} points; allowed: at most {MAX_POINTS} (split the sweep)")
    check_points(sweep)
    return sweep


def _value(key: str, target: str, kind: str, x):
    """TOML value ``x`` (found at ``key``) for the setting ``target`` ("<section>.<field>")."""
    y = fl.coerce(key, kind, x)
    section, field = target.split(".", 1)
    if section == "scenario":
        y = fl.check_scenario_value(key, field, y)
    return y


def _axis(key: str, kind: str, spec: dict, sampling: str) -> Axis:
    _unknown(spec, _AXIS_KEYS, f"axes.{key}.")
    scale = _str(f"axes.{key}.scale", spec.get("scale", "linear"), SCALES)
    if "values" in spec:
        for k in ("low", "high", "num"):
            if k in spec:
                raise ValueError(f"axes.{key}.{k} is not allowed with values; allowed: values, or low/high/num")
        raw = spec["values"]
        if not isinstance(raw, list) or not 1 <= len(raw) <= MAX_POINTS:
            raise ValueError(f"axes.{key}.values={fl.show(raw)} is not allowed; allowed: a non-empty array")
        values = tuple(_value(f"axes.{key}.values", key, kind, x) for x in raw)
        if len(set(values)) != len(values):
            raise ValueError(f"axes.{key}.values={fl.show(raw)} repeats a value; allowed: distinct values")
        return Axis(key=key, values=values, scale=scale)
    if kind != "float":
        raise ValueError(f"axes.{key}.values is missing; allowed: an array of values for this {kind} field")
    for k in ("low", "high"):
        if k not in spec:
            raise ValueError(f"axes.{key}.{k} is missing; allowed: a finite number (or give values)")
    lo = fl.coerce(f"axes.{key}.low", "float", spec["low"])
    hi = fl.coerce(f"axes.{key}.high", "float", spec["high"])
    if not lo <= hi:
        raise ValueError(f"axes.{key}.low={lo!r} > high={hi!r}; allowed: low <= high")
    if scale == "log" and lo <= 0:
        raise ValueError(f"axes.{key}.low={lo!r} is not allowed with scale = 'log'; allowed: low > 0")
    num = None
    if sampling == "grid":
        if "num" not in spec:
            raise ValueError(f"axes.{key}.num is missing; allowed: an integer in [1, {MAX_POINTS}] on a grid")
        num = _int(f"axes.{key}.num", spec["num"], 1, MAX_POINTS)
        if num > 1 and lo == hi:
            raise ValueError(f"axes.{key}: num={num} ticks in an empty range; allowed: low < high, or num = 1")
    elif "num" in spec:
        raise ValueError(f"axes.{key}.num is not allowed with sampling = 'random'; allowed: low, high, scale")
    return Axis(key=key, low=lo, high=hi, num=num, scale=scale)
