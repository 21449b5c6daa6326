"""``payloadctl servo-sim``: a simulated DC servo (eq. 28) on a UDP port, for ``payloadctl experiment``."""

from __future__ import annotations

import json
import signal
import socket
import sys

from . import UsageError


def add_parser(subparsers) -> None:
    """Register ``servo-sim``."""
    p = subparsers.add_parser(
        "servo-sim",
        help="serve a simulated DC servo over UDP on 127.0.0.1",
        description="Integrates the scenario's plant (eq. 28 for paper_vb) in real time and answers the frames of "
        "payloadctl.realtime.protocol, DESCRIBE with the plant's kind, input unit and limits. An actuated scenario's "
        "actuator (paper_vb_actuated: the amplifier's bandwidth and slew rate) acts on every command, stepped at the "
        "scenario's sample time. Prints 'servo-sim "
        "ready udp://HOST:PORT' when it listens, and its counters as one JSON line on exit (SIGINT or SIGTERM).",
    )
    p.add_argument("--port", type=int, required=True, help="UDP port (0: any free port, printed)")
    p.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    p.add_argument("--scenario", default="paper_vb", help="scenario whose plant, payload and x0 are simulated")
    p.add_argument("--payload", type=float, default=None, help="payload, kg (default: the scenario's at t = 0)")
    p.add_argument("--payload-inertia", action="store_true", help="include m_L L^2 in the inertia (a mismatch)")
    p.add_argument("--latency", type=float, default=0.0, help="one-way delay of every received frame, ms")
    p.add_argument("--loss", type=float, default=0.0, help="probability of dropping a received frame")
    p.add_argument("--noise", type=float, default=0.0, help="standard deviation of the angle noise, rad")
    p.add_argument("--encoder-counts", type=int, default=0, help="encoder counts per revolution (0: exact)")
    p.add_argument("--no-velocity", action="store_true", help="report no velocity (the host estimates it)")
    p.add_argument("--watchdog", type=float, default=0.1, help="zero the input after this long without a command, s")
    p.add_argument("--seed", type=int, default=0, help="seed of the noise and the loss")
    p.add_argument("--priority", type=int, default=None, help="SCHED_FIFO priority 1..99 (where permitted)")
    p.add_argument("--ideal-actuator", action="store_true",
                   help="commands reach the plant as received (no actuator model of the scenario)")  # fmt: skip
    p.add_argument("--protocol-version", type=int, default=2, metavar="V",
                   help="wire format version: 2 (default) or 1, a device without DESCRIBE (for testing)")  # fmt: skip
    p.set_defaults(func=run)


def run(args) -> int:
    """Serve until SIGINT or SIGTERM; print the final counters."""
    from dataclasses import replace

    from .. import registry
    from ..realtime.servo_sim import ServoConfig, serve_udp

    if not 0 <= args.port <= 65535:
        raise UsageError(f"--port={args.port!r} is not allowed; allowed: 0..65535")
    if args.protocol_version not in (1, 2):
        raise UsageError(f"--protocol-version={args.protocol_version!r} is not allowed; allowed: 1 or 2")
    scenario = registry.scenario(args.scenario)
    plant = scenario.plant
    if args.payload_inertia:
        if not hasattr(plant, "include_payload_inertia"):
            raise UsageError(f"--payload-inertia is not allowed for scenario {scenario.name!r}; allowed: a DC servo")
        plant = replace(plant, include_payload_inertia=True)
    config = ServoConfig(
        plant=plant,
        payload=float(scenario.payload.values[0]) if args.payload is None else args.payload,
        x0=tuple(scenario.x0),
        latency=args.latency * 1e-3,
        loss=args.loss,
        noise=args.noise,
        encoder_counts=args.encoder_counts,
        report_velocity=not args.no_velocity,
        watchdog=args.watchdog,
        seed=args.seed,
        protocol_version=args.protocol_version,
        actuator=None if args.ideal_actuator else scenario.actuator,
        sample_time=scenario.sample_time,
    )
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((args.host, args.port))
    except OSError as exc:
        sock.close()
        raise UsageError(f"--port={args.port!r} cannot be bound on {args.host}: {exc.strerror or exc}") from None
    # compile the plant kernel before announcing readiness, so that the first frame is answered at once
    from ..realtime.servo_sim import ServoEngine

    ServoEngine(config, 0.0).measure(1e-3)
    host, port = sock.getsockname()
    stopping: list = []
    for s in (signal.SIGINT, signal.SIGTERM):
        signal.signal(s, lambda signum, frame: stopping.append(signum))
    from ..realtime.timing import scheduling

    with scheduling(args.priority, None, report=lambda m: print(f"servo-sim: {m}", file=sys.stderr)):
        print(f"servo-sim ready udp://{host}:{port}", flush=True)
        try:
            engine = serve_udp(config, sock, stop=lambda: bool(stopping))
        finally:
            sock.close()
    print("servo-sim status " + json.dumps(engine.status(), sort_keys=True), flush=True)
    sys.stdout.flush()
    return 0
