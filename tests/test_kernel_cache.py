"""The loops compiled per control law are cached on disk: a second process loads them instead of compiling."""

from __future__ import annotations

import os
import subprocess
import sys

import numba
import pytest

import payloadctl as pc
from payloadctl import registry
from payloadctl.simulation import _kernels


@pytest.mark.parametrize("law", ["smc", "afc"])
def test_a_laws_loop_is_written_to_the_disk_cache(law):
    sc = registry.scenario("paper_va")
    controller = sc.controller(law)
    pc.simulate(sc.plant, controller, duration=0.01)
    loop = _kernels.kernels_for(sc.plant, controller.kernels).run_lanes
    assert isinstance(loop._cache, numba.core.caching.FunctionCache)
    assert os.path.exists(loop._cache._cache_file._index_path)
    assert loop.signatures  # compiled or loaded in this process, so an entry exists for it


def test_a_second_process_loads_the_loop_instead_of_compiling_it():
    code = (
        "import payloadctl as pc; from payloadctl import registry; from payloadctl.simulation import _kernels;"
        "sc = registry.scenario('paper_va'); c = sc.controller('smc'); pc.simulate(sc.plant, c, duration=0.01);"
        "s = _kernels.kernels_for(sc.plant, c.kernels).run_lanes.stats;"
        "print(sum(s.cache_hits.values()), sum(s.cache_misses.values()))"
    )
    # the first process may compile (a cold cache); the second must only load
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True)
    out = subprocess.run([sys.executable, "-c", code], check=True, capture_output=True, text=True).stdout.split()
    assert (int(out[0]), int(out[1])) == (1, 0)


_TWO_LAWS = (
    "import json, sys; import payloadctl as pc; from payloadctl import registry;"
    "from payloadctl.simulation import _kernels; sc = registry.scenario('paper_va'); out = {'file': pc.__file__};"
    "\nfor name in sys.argv[1:]:"
    "\n    c = sc.controller(name); pc.simulate(sc.plant, c, duration=0.01);"
    "\n    s = _kernels.kernels_for(sc.plant, c.kernels).run_lanes.stats;"
    "\n    out[name] = [sum(s.cache_hits.values()), sum(s.cache_misses.values())]"
    "\nout['pid_tag'] = _kernels._law_tag(sc.controller('pid').kernels)"
    "\nprint(json.dumps(out))"
)


def test_editing_one_law_leaves_the_other_laws_loops_in_the_cache(tmp_path):
    """A copy of the package, its own numba cache: after an edit of ``pid.py`` PID's loop has a fresh tag (so it is
    compiled again when next asked for); the super-twisting loop (which imports neither ``pid.py`` nor any other
    law's file) is loaded from the cache."""
    import json
    import shutil
    from pathlib import Path

    src = Path(pc.__file__).resolve().parent
    shutil.copytree(src, tmp_path / "payloadctl", ignore=shutil.ignore_patterns("__pycache__", "*.nb[ci]"))
    env = {**os.environ, "PYTHONPATH": str(tmp_path), "NUMBA_CACHE_DIR": str(tmp_path / "cache")}

    def run(*laws) -> dict:
        done = subprocess.run(
            [sys.executable, "-c", _TWO_LAWS, *laws], env=env, capture_output=True, text=True, check=True
        )
        return json.loads(done.stdout.splitlines()[-1])

    first = run("pid", "st_smc")  # a cold cache: both loops compiled (and written)
    assert Path(first["file"]).resolve() == (tmp_path / "payloadctl" / "__init__.py").resolve()
    assert first["pid"][1] == 1 and first["st_smc"][1] == 1
    law = tmp_path / "payloadctl" / "controllers" / "pid.py"
    law.write_text(law.read_text() + "\n# an edit of the PID law only\n")
    second = run("st_smc")
    assert second["pid_tag"] != first["pid_tag"]  # its sources changed: a fresh tag, so a fresh compilation
    assert second["st_smc"] == [1, 0]  # loaded from the cache
    laws = {f.name for f in (src / "controllers").glob("*.py") if not f.name.startswith("_")} - {"__init__.py"}
    own = {f.name for f in _kernels.law_sources(src / "controllers" / "super_twisting.py")}
    assert own & laws == {"super_twisting.py"}


def test_a_laws_loop_tag_covers_every_piece_the_loop_inlines():
    """The loop's pieces in files of their own (the actuator blocks, the channels, ...) are in every law's tag: an
    edit of any of them gives every law a fresh cache entry (numba itself checks only ``_loop.py``)."""
    from pathlib import Path

    src = Path(pc.__file__).resolve().parent
    files = {f.relative_to(src).as_posix() for f in _kernels.loop_sources(src / "controllers" / "super_twisting.py")}
    for piece in ("simulation/_blocks.py", "actuation.py", "simulation/_integration.py", "simulation/_loop.py"):
        assert piece in files
    imported = {f.relative_to(src).as_posix() for f in _kernels.law_sources(src / "simulation" / "_loop.py")}
    assert imported <= files
    assert not {f for f in files if f.startswith("controllers/") and "super_twisting" not in f} - {
        "controllers/_base.py",
        "controllers/_law_tools.py",
        "controllers/_sliding_surface.py",
    }
