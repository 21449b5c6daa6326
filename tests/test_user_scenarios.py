"""A scenario of one's own wherever a scenario name goes: a factory by import path, or a scenario file."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from payloadctl import registry
from payloadctl.cli import main
from payloadctl.montecarlo import RandomSpec

JOINT = Path(__file__).resolve().parents[1] / "examples" / "dc_motor_joint.py"

TOML = f"""
name = "joint_file"
duration = 2.0
x0 = [0.0, 0.0]
laws = ["smc", "pid"]

[plant]
object = "input_affine"
f_function = "{JOINT}:drift"
g_function = "{JOINT}:gain"
input_min = -4.0
input_max = 4.0
lower = [-3.2, -50.0]
upper = [3.2, 50.0]
default_payload = 0.0
payload_range = [0.0, 1.5]
input_unit = "A"

[payload]
every = 1.0
values = [0.0, 1.5]

[setpoint]
times = [0.0, 1.0]
values = [0.5, 1.0]

[montecarlo]
payload = [0.0, 1.5]
setpoint = [-1.0, 1.0]
setpoint_interval = 1.0

[gains.smc]
gain = 2.5
switching = "tanh"
"""


def _file(tmp_path, text=TOML) -> str:
    path = tmp_path / "joint.toml"
    path.write_text(text)
    return str(path)


def test_a_scenario_file_becomes_a_scenario(tmp_path):
    sc = registry.scenario(_file(tmp_path))
    assert sc.name == "joint_file" and sc.controller_names == ("smc", "pid")
    assert sc.plant.payload_range == (0.0, 1.5) and sc.plant.lower == (-3.2, -50.0)
    smc = sc.controller("smc")
    assert smc.gain == 2.5 and smc.switching == registry.SWITCHING["tanh"] and smc.nominal_plant is sc.plant
    assert sc.payload.values == (0.0, 1.5) and sc.setpoint.times == (0.0, 1.0)
    spec = RandomSpec.for_scenario(sc)
    assert (spec.payload_low, spec.payload_high, spec.setpoint_interval) == (0.0, 1.5, 1.0)


def test_a_factory_by_import_path(tmp_path):
    sc = registry.scenario(f"{JOINT}:scenario")
    assert sc.name == "dc_motor_joint" and sc.ranges.payload == (0.0, 1.5)
    assert sc.quantization == pytest.approx(2 * math.pi / 4096)


@pytest.mark.parametrize(
    ("name", "match"),
    [
        ("nope", r"scenario='nope' is not known; allowed: paper_va, .*; the arm scenarios two_link_payload, "
                 r"six_joint_payload; package.module:factory, path/file.py:factory, or a scenario file"),
        ("no_such_module_here:f", r"'no_such_module_here' does not import \(ModuleNotFoundError"),
        (f"{JOINT}:nothing", r"has no 'nothing'; allowed: a name defined in it"),
        (f"{JOINT}:plant", r"gives an object of type InputAffinePlant; allowed: a factory returning a payloadctl"),
        ("missing.toml", r"scenario file 'missing.toml' does not exist"),
        ("a/b/c.py:f", r"'a/b/c.py' is not a file"),
    ],
)  # fmt: skip
def test_bad_references_are_one_line_errors(name, match, capsys):
    with pytest.raises(ValueError, match=match):
        registry.scenario(name)
    assert main(["simulate", "--scenario", name, "--controller", "smc"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("payloadctl: error: ") and err.count("\n") == 1 and "Traceback" not in err


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (("[montecarlo]", "[monte]"), r"joint.toml: key 'monte' is not known"),
        (('laws = ["smc", "pid"]', 'laws = ["smc", "payload_estx"]'), r"laws contains 'payload_estx'; allowed: smc"),
        (("gain = 2.5", "gian = 2.5"), r"gains.smc.gian is not known; allowed: surface_slope, gain"),
        (("every = 1.0\nvalues = [0.0, 1.5]", "every = 1.0"), r"joint.toml: payload has keys \['every'\]"),
        (("payload = [0.0, 1.5]\nsetpoint", "payload = [-1.0, 1.5]\nsetpoint"), r"masses >= 0 kg"),
        (("lower = [-3.2, -50.0]\nupper = [3.2, 50.0]\n", ""), r"laws contains 'pid'|refused"),
    ],
)
def test_a_bad_file_names_the_key(tmp_path, change, match):
    text = TOML.replace(*change)
    if not change[1]:  # no state box: the AFC would be refused, but these laws are not; ask for it
        text = text.replace('laws = ["smc", "pid"]', 'laws = ["afc"]')
        match = r"laws contains 'afc', refused for this plant: law 'afc' has no default .* stated x1 range"
    with pytest.raises(ValueError, match=match):
        registry.scenario(_file(tmp_path, text))


def test_a_scenario_without_ranges_is_refused_by_montecarlo(tmp_path, capsys):
    path = _file(tmp_path, TOML.split("[montecarlo]")[0] + "[gains.smc]\ngain = 2.5\n")
    assert main(["montecarlo", "--scenario", path, "--controllers", "smc", "--runs", "2"]) == 2
    assert "declares no Monte Carlo ranges; allowed: a scenario with ranges=MonteCarloRanges" in capsys.readouterr().err


def test_simulate_runs_a_scenario_file(tmp_path, capsys):
    out = tmp_path / "out"
    assert (
        main(["simulate", "--scenario", _file(tmp_path), "--controller", "smc", "--out", str(out), "--no-figure"]) == 0
    )
    record = json.loads((out / "joint_file_smc.json").read_text())
    assert record["ok"] and record["at_input_limit"] is False and 0 <= record["input_limit_share"] < 0.5
    assert "control_effort" in capsys.readouterr().out
