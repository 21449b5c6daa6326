"""``payloadctl experiment``: a scenario's references and controller in real time against a device."""

from __future__ import annotations

import math
import sys

import numpy as np

from . import UsageError
from ._common import output_dir


def add_parser(subparsers) -> None:
    """Register ``experiment``."""
    p = subparsers.add_parser(
        "experiment",
        help="run a controller in real time against a device (udp:// or serial://)",
        description="Writes <scenario>_<controller>_log.parquet (or .csv), _metrics.json, _timing.json and "
        "_figure.png into --out. Before the first command the device's DESCRIPTION (wire format version 2) is "
        "checked against the scenario's plant and --rate; a mismatch is refused. Exit code 0 when completed, 2 after "
        "an emergency stop or a refusal, 130 when interrupted.",
    )
    p.add_argument("--device", required=True, help="udp://HOST:PORT or serial:///dev/ttyX[?baud=B]")
    p.add_argument("--scenario", default="paper_vb", help="scenario name (see `payloadctl list`)")
    p.add_argument(
        "--controller", required=True, help="controller short name (any law of the scenario; see `payloadctl list`)"
    )
    p.add_argument("--duration", type=float, default=None, help="run length, s (default: the scenario's)")
    p.add_argument("--rate", type=float, default=1000.0, help="sample rate, Hz (default 1000; at most 10000)")
    p.add_argument("--assume-device", default=None, metavar="KIND",
                   help="for a device of wire format version 1 (no DESCRIBE): state its plant kind (delft-arm, "
                   "delft-arm-full, dc-servo, input-affine) and run unchecked; refused without it")  # fmt: skip
    p.add_argument("--out", default="results", help="output folder")
    p.add_argument("--velocity", default="auto", help="auto, device or difference (filtered angle difference)")
    p.add_argument("--max-angle", type=float, default=math.inf, help="emergency stop when |x1| reaches this, rad")
    p.add_argument("--device-timeout", type=float, default=0.05, help="emergency stop after no answer this long, s")
    p.add_argument("--max-overruns", type=int, default=10, help="emergency stop after more overruns in a row")
    p.add_argument("--priority", type=int, default=None, help="SCHED_FIFO priority 1..99 (where permitted)")
    p.add_argument("--cpu", type=int, default=None, help="pin the loop to this CPU (where permitted)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                   help="override a scenario value, e.g. afc.learning_rate_f=50 (repeatable)")  # fmt: skip
    p.add_argument("--no-figure", action="store_true", help="skip the figure")
    p.set_defaults(func=run)


def _progress(stream):
    """The progress line: counts only the rows added since the last call (a call runs inside a sample)."""
    from ..realtime.runlog import MISSED, NO_REPLY

    tty = stream.isatty()
    seen = {"rows": 0, "missed": 0, "no_reply": 0}

    def show(k: int, N: int, log) -> None:
        new = log.flags[seen["rows"] : log.size]
        seen["rows"] = log.size
        seen["missed"] += int(np.count_nonzero(new & MISSED))
        seen["no_reply"] += int(np.count_nonzero(new & NO_REPLY))
        line = f"experiment: {k}/{N} samples, missed {seen['missed']}, no reply {seen['no_reply']}"
        stream.write(("\r" + line) if tty else (line + "\n"))
        stream.flush()

    return show


def _warn(line: str) -> None:
    print(f"payloadctl: warning: {line}", file=sys.stderr, flush=True)


def run(args) -> int:
    """Resolve the names, run, write the files; 0 completed, 2 emergency stop, 130 interrupted."""
    from .. import registry
    from ..realtime import LoopConfig, open_device
    from ..realtime import run as run_loop
    from ..realtime.describe import kind_code
    from ..realtime.device import DeviceError
    from ..realtime.output import write_outputs
    from ..realtime.timing import check_rate

    check_rate("--rate", args.rate)  # before any work: a rate the loop cannot keep would hang it
    if args.assume_device is not None:
        kind_code(args.assume_device, "--assume-device")
    scenario = registry.resolve_sets(registry.scenario(args.scenario), args.overrides)
    if args.controller not in scenario.controller_names:
        raise UsageError(
            f"controller={args.controller!r} is not known for scenario {scenario.name!r}; allowed: "
            f"{', '.join(scenario.controller_names)}"
        )
    config = LoopConfig(
        rate=args.rate, duration=args.duration, velocity=args.velocity, max_angle=args.max_angle,
        device_timeout=args.device_timeout, max_consecutive_overruns=args.max_overruns,
        priority=args.priority, cpu=args.cpu,
    )  # fmt: skip
    out = output_dir(args.out)
    device = open_device(args.device, assume=args.assume_device, report=_warn)
    try:
        result = run_loop(device, scenario, args.controller, config, progress=_progress(sys.stdout))
    except DeviceError as exc:
        raise UsageError(str(exc)) from None
    if sys.stdout.isatty():
        print()
    stem = f"{scenario.name}_{args.controller}"
    try:
        paths = write_outputs(result, out, stem, scenario.name, args.controller, device.url)
        if not args.no_figure:
            from ..plotting.paper import save
            from ..plotting.realtime import run_figure

            save(
                run_figure(result, f"{scenario.name} / {args.controller} against {device.url}"),
                out / f"{stem}_figure.png",
            )
            paths.append(out / f"{stem}_figure.png")
    except OSError as exc:
        raise UsageError(f"--out={args.out!r} cannot be written: {exc.strerror or exc}") from None
    m, tm = result.metrics, result.timing
    print(f"{scenario.name} / {args.controller} against {device.url}: {result.message}")
    print(
        f"  Table III: max|e| {m.max_abs_error:.4g} rad, IAE {m.iae:.4g} rad, |e|ss {m.steady_state_error:.4g} rad, "
        f"int u^2 dt {m.control_effort:.4g} V^2 s"
    )
    if tm.get("period_p50") is not None:
        print(
            f"  timing: period p50 {tm['period_p50'] * 1e6:.1f} us, p99.9 {tm['period_p99.9'] * 1e6:.1f} us, "
            f"max {tm['period_max'] * 1e6:.1f} us; read-to-write p50 {tm['read_to_write_p50'] * 1e6:.1f} us; "
            f"overruns {tm['overruns']}, missed {tm['missed']}, no reply {tm['no_reply']}"
        )
    print("wrote " + ", ".join(str(p) for p in paths), flush=True)
    if result.outcome.emergency:
        print(f"payloadctl: error: {result.message}", file=sys.stderr)
        return 2
    if result.outcome.name == "INTERRUPTED":
        print(f"payloadctl: {result.message}", file=sys.stderr)
        return 130
    return 0
