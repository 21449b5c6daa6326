import os

os.environ.setdefault("MPLBACKEND", "Agg")
# the CLI's cold-start precompilation (simulation/warmup.py) starts child processes; the suite's own workers
# already use every core, so its commands compile in-process (tests/test_warmup.py tests the children)
os.environ.setdefault("PAYLOADCTL_PRECOMPILE", "0")
