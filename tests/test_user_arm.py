"""An arm of one's own from its URDF: an arm scenario file through the arm commands, its design from the arm.

Checked on the UR5 of ``example-robot-data`` (skipped where that distribution is not installed).
"""

from __future__ import annotations

import json
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from payloadctl.arms import ArmFamily, arm_case, arm_controller, arm_scenario, design_for_arm
from payloadctl.cli import main


def _ur5() -> Path | None:
    try:
        dist = metadata.distribution("example-robot-data")
    except metadata.PackageNotFoundError:
        return None
    path = Path(
        str(dist.locate_file("cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf"))
    )
    return path if path.is_file() else None


UR5 = _ur5()
pytestmark = pytest.mark.skipif(UR5 is None, reason="example-robot-data (its UR5 URDF) is not installed")

CYCLE = """
name = "ur5_pick_place"
[arm]
urdf = "{urdf}"
tool_link = "tool0"

[cycle]
home = [0.0, -1.2, 1.2, 0.0, 0.5, 0.0]
pick = [0.6, -1.0, 1.4, -0.3, 0.6, 0.2]
place = [-0.6, -1.4, 1.0, 0.3, 0.4, -0.2]
times = [0.5, 2.0, 2.5, 4.5, 5.0]
duration = 7.0
mass = 2.0
mass_range = [0.0, 5.0]
pose_spread = 0.2
nominal_payload = 1.0
"""


def _file(tmp_path, text=None) -> str:
    path = tmp_path / "ur5_cycle.toml"
    path.write_text(CYCLE.format(urdf=UR5) if text is None else text)
    return str(path)


def test_the_design_comes_from_the_arm(tmp_path):
    case = arm_case(_file(tmp_path))
    arm = case.arm()
    assert case.name == "ur5_pick_place" and arm.dof == 6 and tuple(arm.torque_limit) == (150, 150, 150, 28, 28, 28)
    design = design_for_arm(arm, case.home, case.mass_range)
    q = np.array(case.home)
    inertia, limit = np.diag(arm.mass_matrix(q, 5.0)), np.asarray(arm.torque_limit)
    free = limit - np.abs(arm.bias(q, np.zeros(6), 5.0))
    assert design.bandwidth == pytest.approx(np.min(np.sqrt(free / (3 * inertia * 0.1))))
    assert design.gain_fraction == pytest.approx(np.min(free / limit)) and design.gain_fraction < 1
    assert case.default_design() == design and ArmFamily(_file(tmp_path)).controller("smc") == design
    smc = arm_controller("smc", arm, case)
    # the switching gain is the design's share of each joint's limit (or 100 f J w^2, if smaller)
    j0 = np.diag(arm.mass_matrix(q, 1.0))[0]
    expected = design.gain_fraction * min(150.0, 100 * j0 * design.bandwidth**2)
    assert smc.joints[0].gain == pytest.approx(expected)
    with pytest.raises(ValueError, match=r"joint 2 needs .* N m to hold 60.0 kg at the home pose, beyond its 150 N m"):
        design_for_arm(arm, case.home, (0.0, 60.0))


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (('tool_link = "tool0"', 'tool_link = "flange"'), r"tool_link='flange' is not a link of the URDF"),
        (("duration = 7.0\n", ""), r"needs cycle.duration"),
        (("home = [0.0, -1.2, 1.2, 0.0, 0.5, 0.0]", "home = [0.0, -1.2]"), r"cycle.pick=.* an array of 2 finite"),
        (("[cycle]", "[cycle]\nspeed = 1.0"), r"has cycle.speed, not known"),
    ],
)
def test_a_bad_arm_file_names_the_key(tmp_path, change, match):
    with pytest.raises(ValueError, match=match):
        arm_case(_file(tmp_path, CYCLE.format(urdf=UR5).replace(*change)))


def test_the_arm_commands_take_the_file(tmp_path, capsys):
    path = _file(tmp_path)
    assert arm_scenario(path, "pid").name == "ur5_pick_place"
    assert main(["simulate", "--scenario", path, "--controller", "pid", "--set", "pid.learning_rate_f=5"]) == 2
    assert "allowed: mass=KG, duration=S, pid.bandwidth=VALUE, pid.integral_fraction=VALUE" in capsys.readouterr().err


@pytest.mark.slow
def test_simulate_runs_the_ur5_cycle(tmp_path):
    out = tmp_path / "out"
    assert (
        main(["simulate", "--scenario", _file(tmp_path), "--controller", "pid", "--out", str(out), "--no-figure"]) == 0
    )
    record = json.loads((out / "ur5_pick_place_pid.json").read_text())
    assert record["ok"] and len(record["joints"]) == 6 and record["tool_max_error"] < 0.3
    assert len(record["torque_limit_share"]) == 6 and all(0 <= x < 0.5 for x in record["torque_limit_share"])


def test_the_share_at_the_torque_limit_counts_clipped_samples():
    from payloadctl.cli.arm_cmds import _limit_share

    # three samples reached, then a divergence (NaN); the last row repeats the held torque and is not a sample
    torque = np.array([[5.0, 1.0], [-5.0, 2.0], [4.0, 3.0], [np.nan, np.nan], [np.nan, np.nan]])
    assert _limit_share(torque, [5.0, 3.0]).tolist() == [2 / 3, 1 / 3]
