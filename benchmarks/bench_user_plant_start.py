"""Time to the first result of a user plant's ``simulate`` in a fresh process (``InputAffinePlant``).

Run it twice with the same ``NUMBA_CACHE_DIR``: the first process compiles the plant's loop, the second loads it
from the disk cache. The plant is the Delft arm written by hand (``tests/user_plants.py``)::

    export NUMBA_CACHE_DIR=$(mktemp -d)
    python benchmarks/bench_user_plant_start.py smc   # compiles
    python benchmarks/bench_user_plant_start.py smc   # loads

Prints the import time, the time of one 2 s ``simulate`` (s) and its last state (the same in every process).
"""

import sys
import time
from pathlib import Path

t0 = time.perf_counter()
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import numpy as np  # noqa: E402

import payloadctl as pc  # noqa: E402
from payloadctl.simulation import simulate  # noqa: E402
from user_plants import USER_ARM  # noqa: E402

law = sys.argv[1] if len(sys.argv) > 1 else "smc"
if law not in ("smc", "afc"):
    raise SystemExit(f"law={law!r} is not allowed; allowed: smc, afc")
controller = pc.SlidingMode() if law == "smc" else pc.AdaptiveFuzzy()
t1 = time.perf_counter()
r = simulate(USER_ARM, controller, duration=2.0, x0=np.array([1.2, 0.0]), payload=1.0, setpoint=1.3)
t2 = time.perf_counter()
print(f"import {t1 - t0:.2f} simulate {t2 - t1:.2f} x_end {r.x[-1].tolist()}")
