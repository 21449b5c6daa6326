"""A law from another distribution: registered by a ``payloadctl.laws`` entry point, it is in ``payloadctl list``,
``simulate``, ``compare`` and ``tune``; a broken entry point stops a command with one line naming it.

The distribution is a module and a ``.dist-info`` folder (``METADATA``, ``entry_points.txt``) in a temporary
site folder, on ``PYTHONPATH`` of a ``payloadctl`` subprocess (no network, nothing installed). Its law is a
subclass of PID with the PID kernels, so its loops are PID's (compiled once for the suite).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

PLUGIN = '''
from dataclasses import dataclass

from payloadctl.controllers import PID
from payloadctl.lawspec import LawSpec, Range
from payloadctl.plants import DelftArm


@dataclass(frozen=True)
class SoftPID(PID):
    """PID at half the default proportional gain (a law of another distribution)."""


SPEC = LawSpec(
    name="ext_pid",
    cls=SoftPID,
    default=lambda plant: SoftPID(proportional_gain=-0.662) if isinstance(plant, DelftArm) else None,
    space={"proportional_gain": Range(1e-2, 1e3, log=True, signed=True)},
)
'''


def _site(tmp_path, name: str, entry: str, module: str | None):
    site = tmp_path / name
    info = site / f"{name}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text(f"[payloadctl.laws]\n{entry}\n")
    if module is not None:
        (site / f"{name}.py").write_text(module)
    return site


def _payloadctl(site, *args, cwd):
    env = {**os.environ, "PYTHONPATH": str(site)}
    cmd = [sys.executable, "-m", "payloadctl", *map(str, args)]
    return subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True, timeout=1200)


def test_a_law_of_another_distribution_is_in_list_simulate_compare_and_tune(tmp_path):
    site = _site(tmp_path, "extlaw", "ext_pid = extlaw:SPEC", PLUGIN)
    listed = _payloadctl(site, "list", cwd=tmp_path)
    assert listed.returncode == 0, listed.stderr
    assert any(line.split()[:2] == ["controller", "ext_pid"] for line in listed.stdout.splitlines())

    short = ["--set", "duration=2"]
    sim = _payloadctl(site, "simulate", "--scenario", "paper_va", "--controller", "ext_pid", *short,
                      "--out", tmp_path / "sim", "--no-figure", cwd=tmp_path)  # fmt: skip
    assert sim.returncode == 0, sim.stderr
    result = json.loads((tmp_path / "sim" / "paper_va_ext_pid.json").read_text())
    assert result["controller"] == "ext_pid"

    cmp_ = _payloadctl(site, "compare", "--scenario", "paper_va", "--controllers", "pid,ext_pid", "--runs", 2,
                       *short, "--out", tmp_path / "cmp", "--no-figures", "--format", "csv", cwd=tmp_path)  # fmt: skip
    assert cmp_.returncode == 0, cmp_.stderr
    assert "ext_pid" in cmp_.stdout

    tune = _payloadctl(site, "tune", "--scenario", "paper_va", "--controller", "ext_pid", "--trials", 2, "--runs", 2,
                       "--sampler", "tpe", *short, "--out", tmp_path / "tune", "--no-progress", "--no-figure",
                       "--format", "csv", cwd=tmp_path)  # fmt: skip
    assert tune.returncode == 0, tune.stderr
    assert "ext_pid" in (tmp_path / "tune" / "best.toml").read_text()


@pytest.mark.parametrize(
    ("entry", "module", "message"),
    [
        ("ext_broken = no_such_module:SPEC", None, "failed to load: ModuleNotFoundError"),
        ("ext_broken = extbroken:SPEC", "SPEC = 42\n", "is a int; allowed: a payloadctl.lawspec.LawSpec"),
        ("pid = extbroken:SPEC", PLUGIN, "declares law 'ext_pid'; allowed: the entry point's own name"),
    ],
)
def test_a_broken_entry_point_is_one_line_naming_it(tmp_path, entry, module, message):
    site = _site(tmp_path, "extbroken", entry, module)
    done = _payloadctl(site, "list", cwd=tmp_path)
    assert done.returncode == 2
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1, done.stderr
    assert lines[0].startswith(f"payloadctl: error: entry point {entry.split(' = ')[0]!r} = ")
    assert message in lines[0]


def test_an_entry_point_may_not_take_a_name_already_taken(tmp_path):
    plugin = PLUGIN.replace('name="ext_pid"', 'name="pd_gravity"')
    site = _site(tmp_path, "extclash", "pd_gravity = extclash:SPEC", plugin)
    done = _payloadctl(site, "list", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.strip() == (
        "payloadctl: error: law name 'pd_gravity' of entry point 'pd_gravity' = 'extclash:SPEC' is already taken by "
        "payloadctl.controllers.pid; allowed: a name of its own (a one-joint law and an arm controller of one name "
        "are one LawSpec)"
    )
