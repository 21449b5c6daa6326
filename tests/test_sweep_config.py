"""Sweep files: the examples load, every kind of bad input is one line naming the key, and nothing is evaluated."""

import math
import string
import tomllib

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from payloadctl.cli import main
from payloadctl.controllers import Switching
from payloadctl.sweep import MAX_POINTS, Sweep, load_sweep, load_sweep_text, point_values
from payloadctl.sweep._config import SAMPLINGS

SMALL = """
[sweep]
name = "small"
controller = "smc"
runs = 2
seed = 3
chunk_size = 2

[scenario]
duration = 10.0

[axes.controller.gain]
values = [2, 10.0]

[axes.controller.boundary_layer]
low = 1.0
high = 100.0
num = 3
scale = "log"
"""


def _error(text: str) -> str:
    with pytest.raises(ValueError) as info:
        load_sweep_text(text)
    msg = str(info.value)
    assert msg and "\n" not in msg
    return msg


def test_small_grid_loads_with_ticks_and_point_order():
    s = load_sweep_text(SMALL)
    assert (s.points, s.chunks, s.runs, s.seed) == (6, 3, 2, 3)
    assert s.axes[0].values == (2.0, 10.0)  # integers become the field's float
    assert s.axes[1].ticks() == (1.0, 10.0, 100.0)
    assert point_values(s, 0) == (("controller.gain", 2.0), ("controller.boundary_layer", 1.0))
    assert point_values(s, 4) == (("controller.gain", 10.0), ("controller.boundary_layer", 10.0))  # last fastest
    assert s.settings == (("scenario.duration", 10.0),)


def test_fingerprint_ignores_comments_and_spelling_of_numbers():
    a = load_sweep_text(SMALL)
    b = load_sweep_text("# a comment\n" + SMALL.replace("values = [2, 10.0]", "values = [2.0, 1e1]"))
    assert a.fingerprint() == b.fingerprint()
    assert a.fingerprint() != load_sweep_text(SMALL.replace("runs = 2", "runs = 3")).fingerprint()


@pytest.mark.parametrize("name, points", [("smc_boundary_layer_vs_gain", 49), ("afc_learning_rates", 49)])
def test_packaged_examples_load(name, points):
    from importlib import resources

    path = resources.files("payloadctl") / "examples" / f"{name}.toml"
    s = load_sweep(path)
    assert (s.name, s.scenario, s.sampling, s.points, len(s.axes)) == (name, "paper_va", "grid", points, 2)
    assert s.common_random_numbers


def test_packaged_arm_example_loads_and_refuses_what_an_arm_has_not():
    from importlib import resources

    s = load_sweep(resources.files("payloadctl") / "examples" / "two_link_smc_design.toml")
    assert (s.scenario, s.controller, s.points, [a.key for a in s.axes]) == (
        "two_link_payload",
        "smc",
        25,
        ["controller.boundary_layer", "controller.bandwidth"],
    )
    head = '[sweep]\nscenario = "two_link_payload"\ncontroller = "smc"\n'
    with pytest.raises(ValueError, match="unknown key 'random.payload_low'; allowed: none"):
        load_sweep_text(head + "[random]\npayload_low = 0.1\n[axes.controller.bandwidth]\nvalues = [10.0]\n")
    with pytest.raises(ValueError, match="unknown key 'axes.controller.gain'; allowed: bandwidth"):
        load_sweep_text(head + "[axes.controller.gain]\nvalues = [1.0]\n")
    with pytest.raises(ValueError, match=r"sweep point 1 \(controller.gain_fraction=2.0\): gain_fraction=2.0"):
        load_sweep_text(head + "[axes.controller.gain_fraction]\nvalues = [0.5, 2.0]\n")


def test_default_name_from_the_file_name():
    text = SMALL.replace('name = "small"\n', "")
    assert load_sweep_text(text, default_name="my sweep (2)").name == "my_sweep__2_"
    assert load_sweep_text(text, default_name=".hidden").name == "sweep_.hidden"


def test_switching_by_registry_name():
    s = load_sweep_text(SMALL + '\n[controller]\nswitching = "tanh"\n')
    assert dict(s.settings)["controller.switching"] is Switching.TANH
    assert "allowed: one of 'sgn', 'sat', 'tanh'" in _error(SMALL + '\n[controller]\nswitching = "TANH"\n')


def test_random_sampling_is_deterministic_and_inside_the_range():
    text = SMALL.replace("chunk_size = 2", 'chunk_size = 2\nsampling = "random"\nsamples = 20').replace("num = 3\n", "")
    s = load_sweep_text(text)
    assert s.points == 20
    values = [dict(point_values(s, i)) for i in range(20)]
    assert values == [dict(point_values(load_sweep_text(text), i)) for i in range(20)]
    bl = [v["controller.boundary_layer"] for v in values]
    assert all(1.0 <= x <= 100.0 for x in bl) and len(set(bl)) == 20
    assert {v["controller.gain"] for v in values} == {2.0, 10.0}


@pytest.mark.parametrize(
    "change, expected",
    [
        (("runs = 2", "rnus = 2"), "unknown key 'sweep.rnus'; allowed: name, scenario, controller, runs"),
        (('name = "small"', 'name = ".."'), "sweep.name='..' is not allowed; allowed: ASCII letters"),
        (("runs = 2", "runs = 0"), "sweep.runs=0 is not allowed; allowed: an integer in [1, 10000000]"),
        (("runs = 2", 'runs = "2"'), "sweep.runs='2' is not allowed"),
        (("runs = 2", "runs = 2.0"), "sweep.runs=2.0 is not allowed"),
        (
            ('controller = "smc"', 'controller = "nope"'),
            "sweep.controller='nope' is not allowed; allowed: 'smc', 'afc'",
        ),
        (("duration = 10.0", "duration = -1.0"), "scenario.duration=-1.0 is not allowed; allowed: a number > 0 (s)"),
        (("duration = 10.0", "duration = nan"), "scenario.duration=nan (float) is not allowed"),
        (("duration = 10.0", "durations = 1.0"), "unknown key 'scenario.durations'; allowed: duration, sample_time"),
        (("duration = 10.0", "duration = true"), "scenario.duration=True (boolean) is not allowed"),
        (("values = [2, 10.0]", "values = [2, -10.0]"), "gain=-10.0 is not allowed; allowed: a finite number >= 0"),
        (("values = [2, 10.0]", "values = []"), "axes.controller.gain.values=[] is not allowed"),
        (("values = [2, 10.0]", "values = [2, 2.0]"), "repeats a value"),
        (("values = [2, 10.0]", 'values = ["2"]'), "axes.controller.gain.values='2' (string) is not allowed"),
        (("low = 1.0", "low = 0.0"), "axes.controller.boundary_layer.low=0.0 is not allowed with scale = 'log'"),
        (("low = 1.0", "low = 1000.0"), "axes.controller.boundary_layer.low=1000.0 > high=100.0"),
        (("num = 3", "num = 0"), "axes.controller.boundary_layer.num=0 is not allowed"),
        (("num = 3", ""), "axes.controller.boundary_layer.num is missing"),
        (('scale = "log"', 'scale = "ln"'), "axes.controller.boundary_layer.scale='ln' is not allowed"),
        (("[axes.controller.gain]", "[axes.controller.gains]"), "unknown key 'axes.controller.gains'; allowed:"),
        (("[axes.controller.gain]", "[axes.control.gain]"), "unknown key 'axes.control'; allowed: scenario"),
        (("num = 3", "num = 3\nstep = 2"), "unknown key 'axes.controller.boundary_layer.step'"),
        (("chunk_size = 2", "chunk_size = 2\nsamples = 4"), "sweep.samples is not allowed with sampling = 'grid'"),
        (("chunk_size = 2", 'chunk_size = 2\nsampling = "random"'), "sweep.samples is missing"),
        (("num = 3", "num = 100000"), f"the grid has 200000 points; allowed: at most {MAX_POINTS}"),
        (("[scenario]", "scenario = 3\n[scenarios]"), "unknown key 'scenarios'"),
        (("duration = 10.0", "duration = 10.0\nsample_time = 0.003"), "does not divide duration"),
        (("duration = 10.0", "duration = 1e300"), "samples; allowed: at most 1e+10"),
        (("duration = 10.0", "duration = 10.0\n[random]\npayload_low = 3.0"), "payload_low=3.0 > payload_high=2.0"),
        (("duration = 10.0", '[random]\nperturbed_parameters = ["mass"]'), "has 'mass'; allowed: spring_constant"),
    ],
)
def test_bad_input_is_one_line_naming_the_key(change, expected):
    old, new = change
    assert old in SMALL
    assert expected in _error(SMALL.replace(old, new, 1))


def test_axis_and_fixed_setting_of_the_same_key_is_refused():
    assert "also a fixed setting" in _error(SMALL + "\n[controller]\ngain = 3.0\n")


def test_invalid_toml_and_bytes():
    assert _error("[sweep\n").startswith("sweep file is not valid TOML: ")
    assert "not UTF-8" in _error(b"\xff\xfe[sweep]")
    assert _error("") == "axes is empty; allowed: at least one [axes.<section>.<field>] table"


def test_nothing_is_evaluated(tmp_path):
    marker = tmp_path / "pwned"
    code = f"__import__('os').system('touch {marker}')"
    for old, new in (("duration = 10.0", f'duration = "{code}"'), ("values = [2, 10.0]", f'values = ["{code}"]')):
        assert "is not allowed" in _error(SMALL.replace(old, new))
    assert not marker.exists()


def test_cli_prints_one_line_and_exits_2(tmp_path, capsys):
    path = tmp_path / "bad.toml"
    path.write_text(SMALL.replace("runs = 2", "runs = -1"))
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("payloadctl: error: sweep.runs=-1 is not allowed")
    assert not (tmp_path / "out").exists()  # validated before anything ran or was written
    assert main(["sweep", str(tmp_path / "missing.toml")]) == 2
    assert "no sweep file" in capsys.readouterr().err
    assert main(["sweep", str(path), "--scheduler", "localhost"]) == 2
    assert "--scheduler='localhost' is not allowed" in capsys.readouterr().err


# ---------------------------------------------------------------------------------------------- property tests
def _toml_value(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf") if math.isinf(x) else repr(x)
    if isinstance(x, int):
        return str(x)
    if isinstance(x, str):
        return '"' + x.replace("\\", "\\\\").replace('"', '\\"') + '"'
    return "[" + ", ".join(_toml_value(e) for e in x) + "]"


def _toml(doc: dict) -> str:
    """A tiny TOML writer for tables of tables of scalars and arrays (what sweep files are)."""
    lines = []

    def table(prefix, t):
        scalars = {k: x for k, x in t.items() if not isinstance(x, dict)}
        if prefix:
            lines.append(f"[{prefix}]")
        lines.extend(f'"{k}" = {_toml_value(x)}' for k, x in scalars.items())
        for k, x in t.items():
            if isinstance(x, dict):
                table(f'{prefix}."{k}"' if prefix else f'"{k}"', x)

    table("", doc)
    return "\n".join(lines) + "\n"


_NAMES = st.text(string.ascii_letters + "_.", min_size=1, max_size=8)
_SCALARS = st.one_of(
    st.booleans(),
    st.integers(-(2**63), 2**63 - 1),
    st.integers(-3, 20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-5, 200),
    st.sampled_from(["paper_va", "paper_vb", "smc", "afc", "grid", "random", "log", "linear", "sat", "sgn", "x"]),
)
_VALUES = st.one_of(_SCALARS, st.lists(_SCALARS, max_size=4))
_SWEEP = st.fixed_dictionaries(
    {},
    optional={
        "name": st.one_of(st.just("s"), _VALUES),
        "scenario": st.one_of(st.sampled_from(["paper_va", "paper_vb"]), _VALUES),
        "controller": st.one_of(st.sampled_from(["smc", "afc"]), _VALUES),
        "runs": st.one_of(st.integers(1, 4), _VALUES),
        "seed": st.one_of(st.integers(0, 2**63), _VALUES),
        "chunk_size": st.one_of(st.integers(1, 4), _VALUES),
        "sampling": st.one_of(st.sampled_from(SAMPLINGS), _VALUES),
        "samples": st.one_of(st.integers(1, 4), _VALUES),
        "common_random_numbers": _VALUES,
    },
)
_FIELDS = st.sampled_from(
    ["gain", "boundary_layer", "surface_slope", "switching", "learning_rate_f", "learning_rate_g", "normalised",
     "duration", "sample_time", "spring_constant", "payload_high", "payload_low", "nope"]
)  # fmt: skip
_AXIS = st.fixed_dictionaries(
    {},
    optional={
        "values": st.one_of(st.lists(st.floats(0.1, 50), min_size=1, max_size=3, unique=True), _VALUES),
        "low": st.one_of(st.floats(0.01, 10), _SCALARS),
        "high": st.one_of(st.floats(10, 100), _SCALARS),
        "num": st.one_of(st.integers(1, 3), _SCALARS),
        "scale": st.one_of(st.sampled_from(["linear", "log"]), _SCALARS),
        "junk": _SCALARS,
    },
)
_SECTION = st.sampled_from(["scenario", "plant", "controller", "random", "other"])
_DOCS = st.fixed_dictionaries(
    {"sweep": _SWEEP},
    optional={
        "scenario": st.dictionaries(_FIELDS, _VALUES, max_size=2),
        "controller": st.dictionaries(_FIELDS, _VALUES, max_size=2),
        "random": st.dictionaries(_FIELDS, _VALUES, max_size=2),
        "axes": st.dictionaries(_SECTION, st.dictionaries(_FIELDS, _AXIS, min_size=1, max_size=2), max_size=2),
        "extra": _VALUES,
    },
)


def _loads_or_one_line(text) -> None:
    try:
        sweep = load_sweep_text(text)
    except ValueError as exc:
        msg = str(exc)
        assert msg and "\n" not in msg and len(msg) < 400
        return
    assert isinstance(sweep, Sweep) and 1 <= sweep.points <= MAX_POINTS
    assert load_sweep_text(text).fingerprint() == sweep.fingerprint()
    point_values(sweep, sweep.points - 1)


_FAST = settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])


@_FAST
@given(_DOCS)
def test_property_structured_documents_load_or_give_one_line(doc):
    text = _toml(doc)
    tomllib.loads(text)  # the writer makes valid TOML; the loader decides the rest
    _loads_or_one_line(text)


@_FAST
@given(_DOCS, st.integers(0, 10**6), st.sampled_from(["", "=", "[", "]", '"', "\n", "x", "1e", "[[a]]\n", "\x00"]))
def test_property_mangled_documents_load_or_give_one_line(doc, where, junk):
    text = _toml(doc)
    i = where % (len(text) + 1)
    _loads_or_one_line(text[:i] + junk + text[i + 1 :])


@_FAST
@given(st.one_of(st.text(max_size=200), st.binary(max_size=200)))
def test_property_random_text_loads_or_gives_one_line(text):
    _loads_or_one_line(text)


@_FAST
@given(_DOCS)
def test_property_valid_documents_load_from_small_sweep_edits(doc):
    # graft random [sweep] entries onto a valid file: the result is valid or refused in one line
    base = tomllib.loads(SMALL)
    base["sweep"].update(doc["sweep"])
    _loads_or_one_line(_toml(base))
