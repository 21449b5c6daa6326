"""Timing of the real-time loop against ``payloadctl servo-sim`` on this machine (loopback UDP).

For each scheduling mode (default scheduler; SCHED_FIFO for the loop and for servo-sim where the OS permits) and
each rate, the AFC runs ``--duration`` s, ``--repeats`` times; every figure is the median over the repeats of
the run's statistic (period percentiles, overrun rate, read-to-write latency). Then the compute time per sample
(the reference and the law, from the end of the read to the start of the write) and the read-to-write latency
of the SMC and the AFC at 1 kHz. Writes the JSON and the "Real-time loop" section of BENCHMARKS.md (between its
markers; the rest of the page is left as it is).

    python benchmarks/bench_realtime.py --duration 3 --repeats 3 --json benchmarks/realtime.json \
        --markdown BENCHMARKS.md
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import signal
import subprocess
import sys
from pathlib import Path

import numpy as np
from _common import cpu_model

from payloadctl import registry
from payloadctl.realtime import LoopConfig, open_device, run

BEGIN, END = "<!-- realtime:begin -->", "<!-- realtime:end -->"
KEYS = ("period_p50", "period_p99", "period_p99.9", "period_max", "period_std", "overrun_rate", "missed_rate",
        "no_reply", "read_to_write_p50", "read_to_write_p99", "compute_p50", "compute_p99")  # fmt: skip


class Servo:
    def __init__(self, priority: int | None) -> None:
        args = [sys.executable, "-m", "payloadctl", "servo-sim", "--port", "0"]
        if priority is not None:
            args += ["--priority", str(priority)]
        self.proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        assert self.proc.stdout is not None
        line = self.proc.stdout.readline()
        if not line.startswith("servo-sim ready"):
            raise RuntimeError(
                f"servo-sim did not start: {line!r} {self.proc.stderr.read() if self.proc.stderr else ''}"
            )
        self.url = line.split()[-1]

    def close(self) -> None:
        self.proc.send_signal(signal.SIGINT)
        self.proc.communicate(timeout=60)


def measure(url: str, controller: str, rate: float, duration: float, priority: int | None) -> dict:
    scenario = registry.scenario("paper_vb")
    config = LoopConfig(rate=rate, duration=duration, device_timeout=1.0, max_consecutive_overruns=10**9,
                        priority=priority)  # fmt: skip
    result = run(open_device(url), scenario, controller, config)
    out = dict(result.timing)
    out["fifo"] = bool(result.scheduling.get("fifo"))
    return out


def median(runs: list[dict]) -> dict:
    return {k: float(np.median([r[k] for r in runs if r.get(k) is not None])) for k in KEYS}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--duration", type=float, default=5.0)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--rates", default="250,500,1000,2000,5000")
    p.add_argument("--priority", type=int, default=50, help="SCHED_FIFO priority of the loop (servo-sim: +10)")
    p.add_argument("--json", default="benchmarks/realtime.json")
    p.add_argument("--markdown", default=None, help="BENCHMARKS.md to update")
    args = p.parse_args(argv)
    rates = [float(r) for r in args.rates.split(",")]
    report: dict = {"cpu": cpu_model(), "python": platform.python_version(), "platform": platform.platform(),
                    "duration": args.duration, "repeats": args.repeats, "sweep": [], "compute": [],
                    "load_average_start": os.getloadavg()[0]}  # fmt: skip
    for mode, prio in (("default", None), ("fifo", args.priority)):
        servo = Servo(None if prio is None else min(99, prio + 10))
        try:
            for rate in rates:
                runs = [measure(servo.url, "afc", rate, args.duration, prio) for _ in range(args.repeats)]
                row = {"mode": mode, "rate": rate, "fifo_obtained": all(r["fifo"] for r in runs), **median(runs)}
                report["sweep"].append(row)
                print(json.dumps(row), flush=True)
            if mode == "fifo" or prio is None:
                for controller in ("smc", "afc"):
                    runs = [measure(servo.url, controller, 1000.0, args.duration, prio) for _ in range(args.repeats)]
                    row = {"mode": mode, "controller": controller, **median(runs)}
                    report["compute"].append(row)
                    print(json.dumps(row), flush=True)
        finally:
            servo.close()
    report["load_average_end"] = os.getloadavg()[0]
    for mode in ("default", "fifo"):
        ok = [r["rate"] for r in report["sweep"] if r["mode"] == mode and r["overrun_rate"] < 1e-3]
        report[f"highest_rate_{mode}"] = max(ok) if ok else None
    Path(args.json).write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
    if args.markdown:
        render(report, Path(args.markdown), argv if argv is not None else sys.argv[1:])
    return 0


def render(report: dict, path: Path, argv) -> None:
    us = 1e6
    lines = [BEGIN, "## Real-time loop (`benchmarks/bench_realtime.py`)", ""]
    load = ""
    if "load_average_start" in report:
        load = f" (1-minute load average {report['load_average_start']:.1f} at the start, "
        load += f"{report['load_average_end']:.1f} at the end)"
    lines.append(f"- Machine: {report['cpu']} (`lscpu | grep \"Model name\"`), {report['platform']}, Python "
                 f"{report['python']}; under other load while this ran{load}")  # fmt: skip
    lines.append(f"- Command: `python benchmarks/bench_realtime.py {' '.join(argv)}`")
    lines.append(f"- The AFC of `paper_vb` against `payloadctl servo-sim` over loopback UDP, {report['duration']:g} s "
                 f"per run; every figure is the median over {report['repeats']} runs of that run's statistic. "
                 "Overrun: a sample whose work ended after the next deadline (the deadlines it skipped are "
                 "missed).")  # fmt: skip
    head = "| scheduling | rate | period p50 | p99 | p99.9 | max | overruns | missed | read-to-write p50 | p99 |"
    lines += ["", head, "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in report["sweep"]:
        mode = "SCHED_FIFO" if r["mode"] == "fifo" and r["fifo_obtained"] else "default"
        lines.append(
            f"| {mode} | {r['rate'] / 1e3:g} kHz | {r['period_p50'] * us:.1f} us | {r['period_p99'] * us:.1f} us | "
            f"{r['period_p99.9'] * us:.0f} us | {r['period_max'] * us:.0f} us | {100 * r['overrun_rate']:.2f} % | "
            f"{100 * r['missed_rate']:.2f} % | {r['read_to_write_p50'] * us:.0f} us | "
            f"{r['read_to_write_p99'] * us:.0f} us |"
        )
    for mode in ("default", "fifo"):
        best = report.get(f"highest_rate_{mode}")
        name = "SCHED_FIFO" if mode == "fifo" else "the default scheduler"
        lines.append("")
        lines.append(f"Highest rate tested with under 0.1 % overruns, {name}: "
                     f"{'none of those tested' if best is None else f'{best / 1e3:g} kHz'}.")  # fmt: skip
    lines += ["", "Compute time per sample at 1 kHz (reference and law: from the end of the read to the start of the "
              "write) and read-to-write latency (with the UDP round trip to servo-sim):", "",
              "| scheduling | controller | compute p50 | compute p99 | read-to-write p50 | read-to-write p99 |",
              "|---|---|---:|---:|---:|---:|"]  # fmt: skip
    for r in report["compute"]:
        lines.append(
            f"| {'SCHED_FIFO' if r['mode'] == 'fifo' else 'default'} | {r['controller'].upper()} | "
            f"{r['compute_p50'] * us:.1f} us | {r['compute_p99'] * us:.1f} us | {r['read_to_write_p50'] * us:.0f} us | "
            f"{r['read_to_write_p99'] * us:.0f} us |"
        )
    lines.append(END)
    section = "\n".join(lines) + "\n"
    text = path.read_text() if path.exists() else ""
    if BEGIN in text and END in text:
        head, rest = text.split(BEGIN, 1)
        text = head + section.rstrip("\n") + rest.split(END, 1)[1]
    else:
        text = text.rstrip("\n") + "\n\n" + section
    path.write_text(text)


if __name__ == "__main__":
    sys.exit(main())
