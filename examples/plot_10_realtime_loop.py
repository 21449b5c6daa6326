"""
The real-time loop against a simulated servo
============================================

The paper's Section V-B experiment runs its laws at 1 kHz against a DC servo. ``payloadctl.realtime.run`` is that
loop: at every sample it reads the device, computes the reference and the law, writes the input and logs the
timing. Here the device is ``payloadctl servo-sim``, the simulated servo of eq. (28) served over UDP on
127.0.0.1 by a process of its own, and the AFC of ``paper_vb`` runs against it for 3 s (the paper's experiment is
100 s; ``payloadctl experiment`` runs it in full). The last panel is the histogram of the time between the starts
of consecutive samples: how closely the loop kept its 1 ms period on the machine that built this page, with the
operating system's default scheduler (``--priority`` asks for SCHED_FIFO where it is permitted).
"""

import subprocess
import sys

import numpy as np

from payloadctl import registry
from payloadctl.plotting.realtime import run_figure
from payloadctl.realtime import LoopConfig, open_device, run

server = subprocess.Popen(  # payloadctl servo-sim --port 0: any free port, printed on its first line
    [sys.executable, "-m", "payloadctl", "servo-sim", "--port", "0", "--scenario", "paper_vb"],
    stdout=subprocess.PIPE,
    text=True,
)
try:
    url = server.stdout.readline().split()[-1]  # "servo-sim ready udp://127.0.0.1:PORT"
    scenario = registry.scenario("paper_vb")
    result = run(open_device(url), scenario, "afc", LoopConfig(rate=1000.0, duration=3.0))
finally:
    server.terminate()
    server.wait()

periods = np.diff(result.log.t_start[np.isfinite(result.log.t_start)]) * 1e6  # us
print(result.message)
print(f"IAE {result.metrics.iae:.3e} rad over {result.log.size} samples")
print(f"period: median {np.median(periods):.1f} us, p99 {np.percentile(periods, 99):.1f} us")

# %%
# Tracking, input and the period's histogram
# ------------------------------------------
# The measured timing of longer runs, and on a machine that grants SCHED_FIFO, is on the :doc:`/performance`
# page ("Real-time loop").
fig = run_figure(result, "paper_vb, AFC against payloadctl servo-sim, 3 s at 1 kHz")
