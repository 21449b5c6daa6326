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
