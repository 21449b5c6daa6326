"""A user plant's loops are cached on disk under the fingerprint of its functions, and never loaded stale."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
import types
from pathlib import Path

import numba
import numpy as np
import pytest

import payloadctl as pc
from payloadctl.simulation import _kernels
from payloadctl.simulation._fingerprint import fingerprint

sys.path.insert(0, str(Path(__file__).parent))
from user_plants import USER_ARM  # noqa: E402


def _module(source: str, **values) -> types.ModuleType:
    """A module of its own made from ``source`` (numba imported), with ``values`` as its globals."""
    mod = types.ModuleType("fingerprint_case")
    mod.__dict__.update(numba=numba, math=math, np=np, **values)
    exec(textwrap.dedent(source), mod.__dict__)
    return mod


SOURCE = """
@numba.njit
def f(x, m):
    return -K * math.sin(x[0]) / m

@numba.njit
def g(x, m):
    return 1.0
"""


def test_the_same_functions_have_one_fingerprint_and_a_global_value_changes_it():
    mod = _module(SOURCE, K=4.0)
    first = fingerprint(mod.f, mod.g)
    assert first is not None and first == fingerprint(mod.f, mod.g)
    assert first == fingerprint(_module(SOURCE, K=4.0).f, mod.g)  # the same code and values, another module object
    mod.K = 9.0  # numba would freeze 9.0 into a new compilation: so the fingerprint changes
    assert fingerprint(mod.f, mod.g) != first
    mod.K = 4.0
    assert fingerprint(mod.f, mod.g) == first
    assert fingerprint(mod.g, mod.f) != first  # f and g are not interchangeable


def test_code_constants_closures_callees_and_options_change_it():
    base = _module(SOURCE, K=4.0)
    ref = fingerprint(base.f, base.g)
    assert fingerprint(base.f, _module(SOURCE.replace("return 1.0", "return 2.0"), K=4.0).g) != ref  # a constant
    assert fingerprint(_module(SOURCE.replace("-K *", "K *"), K=4.0).f, base.g) != ref  # the code

    def closure(k):
        return lambda x, m: k * x[0]

    assert fingerprint(closure(1.0), base.g) == fingerprint(closure(1.0), base.g)
    assert fingerprint(closure(1.0), base.g) != fingerprint(closure(2.0), base.g)

    callee = """
    @numba.njit
    def h(x):
        return BODY

    @numba.njit
    def f(x, m):
        return h(x[0])
    """
    one = _module(callee.replace("BODY", "2.0 * x"))
    two = _module(callee.replace("BODY", "3.0 * x"))
    assert fingerprint(one.f, base.g) != fingerprint(two.f, base.g)  # the callee's body
    fast = numba.njit(fastmath=True)(base.f.py_func)
    assert fingerprint(fast, base.g) != ref  # other compile options, other machine code


def test_what_it_cannot_hash_exactly_has_no_fingerprint():
    base = _module(SOURCE, K=4.0)
    assert fingerprint(_module(SOURCE, K=[4.0]).f, base.g) is None  # a list: numba would freeze its contents
    user_module = types.ModuleType("constants")
    user_module.K = 4.0
    uses_module = _module(SOURCE.replace("-K", "-c.K"), c=user_module)
    assert fingerprint(uses_module.f, base.g) is None  # a user module's attributes could change
    called = _module("""
    @numba.njit
    def h(x):
        return 2.0 * x

    @numba.njit
    def f(x, m):
        return h(x[0])
    """)
    assert fingerprint(called.f, base.g) is not None
    called.h(1.0)  # compiled now, with the globals of now: a later change would not reach it
    assert fingerprint(called.f, base.g) is None
    base.f(np.zeros(2), 1.0)  # the plant's own functions are compiled afresh for the loop: still cacheable
    assert fingerprint(base.f, base.g) is not None


def test_functions_imported_from_math_and_numpy_are_hashed_by_name():
    source = SOURCE.replace("math.sin", "sin")
    with_math = fingerprint(_module(source, K=4.0, sin=math.sin).f, _module(SOURCE, K=4.0).g)
    with_numpy = fingerprint(_module(source, K=4.0, sin=np.sin).f, _module(SOURCE, K=4.0).g)
    assert with_math is not None and with_numpy is not None and with_math != with_numpy
    assert fingerprint(_module(source, K=4.0, sin=lambda x: x).f, _module(SOURCE, K=4.0).g) is None  # not a library


PLANT_MODULE = """
import numba

K = {K}


@numba.njit
def f(x, m):
    return -K * x[0]


@numba.njit
def g(x, m):
    return 1.0
"""

RUN = """
import math, sys
sys.path.insert(0, sys.argv[1])
import payloadctl as pc
import plantmod
from payloadctl.simulation import _kernels
from payloadctl.simulation.simulate import integrate_open_loop
plant = pc.InputAffinePlant(order=2, f_function=plantmod.f, g_function=plantmod.g)
x = integrate_open_loop(plant, [1.0, 0.0], 0.0, 1.0, 1000)
stats = _kernels.plant_kernels(plant)._rk4_step.stats
print(x[0], sum(stats.cache_hits.values()), sum(stats.cache_misses.values()))
"""


def test_a_changed_global_in_the_plants_file_is_compiled_again_not_loaded(tmp_path):
    """x'' = -K x from x(0) = 1 for 1 s: cos(sqrt(K)). The second process with the same file loads the RK4 from the
    cache; after K changes in the file, the next one compiles again and gets the new K's answer."""
    # no .pyc: a file rewritten within the same second at the same size could be imported from a stale one
    env = {**os.environ, "NUMBA_CACHE_DIR": str(tmp_path / "cache"), "PYTHONDONTWRITEBYTECODE": "1"}

    def run(K):
        (tmp_path / "plantmod.py").write_text(PLANT_MODULE.format(K=K))
        out = subprocess.run(
            [sys.executable, "-c", RUN, str(tmp_path)], env=env, check=True, capture_output=True, text=True
        ).stdout.split()
        return float(out[0]), int(out[1]), int(out[2])

    first = run(4.0)
    assert first[1:] == (0, 1) and first[0] == pytest.approx(math.cos(2.0), abs=1e-9)
    assert run(4.0) == (first[0], 1, 0)  # loaded
    changed = run(9.0)
    assert changed[1:] == (0, 1) and changed[0] == pytest.approx(math.cos(3.0), abs=1e-9)  # compiled anew
    assert run(9.0) == (changed[0], 1, 0)


def test_a_second_process_loads_a_user_plants_loop_instead_of_compiling_it():
    smc = pc.SlidingMode()
    kw = dict(duration=0.05, x0=np.array([1.2, 0.0]), payload=1.0, setpoint=1.3)
    here = pc.simulate(USER_ARM, smc, **kw)  # compiled or loaded here: on disk now
    code = (
        "import sys; sys.path.insert(0, sys.argv[1]); import numpy as np, payloadctl as pc;"
        "from payloadctl.simulation import _kernels; from user_plants import USER_ARM; smc = pc.SlidingMode();"
        "r = pc.simulate(USER_ARM, smc, duration=0.05, x0=np.array([1.2, 0.0]), payload=1.0, setpoint=1.3);"
        "s = _kernels.kernels_for(USER_ARM, smc.kernels).run_lanes.stats;"
        "print(repr(float(r.x[-1, 0])), sum(s.cache_hits.values()), sum(s.cache_misses.values()))"
    )
    tests = str(Path(__file__).parent)
    out = subprocess.run([sys.executable, "-c", code, tests], check=True, capture_output=True, text=True).stdout
    x_end, hits, misses = out.split()
    assert (int(hits), int(misses)) == (1, 0)
    assert float(x_end) == float(here.x[-1, 0])
    assert isinstance(_kernels.kernels_for(USER_ARM, smc.kernels).run_lanes._cache, numba.core.caching.FunctionCache)
