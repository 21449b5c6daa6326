import os

import pytest

os.environ.setdefault("MPLBACKEND", "Agg")
# the CLI's cold-start precompilation (simulation/warmup.py) starts child processes; the suite's own workers
# already use every core, so its commands compile in-process (tests/test_warmup.py tests the children)
os.environ.setdefault("PAYLOADCTL_PRECOMPILE", "0")


@pytest.fixture(scope="session")
def reproduced():
    """``experiments.reproduce()`` once per test process: the paper's Tables I and III and figures' data, read (never
    changed) by ``test_experiments.py`` and ``test_plotting.py``."""
    from payloadctl import experiments

    return experiments.reproduce()
