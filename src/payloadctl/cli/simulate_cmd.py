"""``payloadctl simulate``: one run of a registered scenario, its metrics (printed and JSON) and its figure."""

from __future__ import annotations

from . import UsageError
from ._common import json_number, output_dir


def add_parser(subparsers) -> None:
    """Register ``simulate``."""
    p = subparsers.add_parser("simulate", help="run one scenario with one controller")
    p.add_argument("--scenario", required=True, help="scenario name (see `payloadctl list`)")
    p.add_argument("--controller", required=True, help="controller short name (see `payloadctl list`)")
    p.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a scenario value, e.g. smc.gain=8 or duration=20 (SI units; repeatable)",
    )
    p.add_argument("--out", default="results", help="folder for <scenario>_<controller>.json and .png")
    p.add_argument("--no-figure", action="store_true", help="skip the figure")
    p.set_defaults(func=run)


def run(args) -> int:
    """Resolve the names, run, print the metrics, write JSON and PNG; 1 if the run diverged."""
    from .. import registry
    from .._io import write_json
    from ..experiments import effort_unit
    from ..simulation.simulate import INPUT_LIMIT_SHARE
    from . import arm_cmds

    if arm_cmds.is_arm(args.scenario):
        return arm_cmds.simulate(args)
    scenario = registry.resolve_sets(registry.scenario(args.scenario), args.overrides)
    if args.controller not in scenario.controller_names:
        raise UsageError(
            f"controller={args.controller!r} is not known for scenario {scenario.name!r}; allowed: "
            f"{', '.join(scenario.controller_names)}"
        )
    out = output_dir(args.out)
    from ..simulation.warmup import precompile, single

    # a cold cache: the loop's shared callees in a helper process while this one compiles the law's own
    precompile([[single(scenario, args.controller)]])
    result = scenario.simulate(args.controller)
    m = result.metrics.as_dict()
    print(f"{scenario.name} / {args.controller}: {result.message}")
    effort = effort_unit(scenario)
    units = {"control_effort": effort, "total_variation": effort.split("^")[0], "input_limit_share": ""}
    for name, value in m.items():
        print(f"  {name:<20} {value:.6g} {units.get(name, 'rad')}".rstrip())
    share = result.input_limit_share
    if result.at_input_limit:
        print(f"  warning: the input sat at its limit for {100 * share:.1f} % of the samples (more than "
              f"{100 * INPUT_LIMIT_SHARE:g} %): the law has no authority left")  # fmt: skip
    stem = f"{scenario.name}_{args.controller}"
    record = {
        "scenario": scenario.name,
        "controller": args.controller,
        "overrides": list(args.overrides),
        "ok": result.ok,
        "status": result.status.name,
        "message": result.message,
        "diverged_at": result.diverged_at,
        "input_limit_share": json_number(share),
        "at_input_limit": result.at_input_limit,
        "metrics": {k: json_number(v) for k, v in m.items()},
    }
    try:
        write_json(out / f"{stem}.json", record)
        written = [out / f"{stem}.json"]
        if not args.no_figure:
            from ..plotting.paper import run_figure, save

            save(run_figure(scenario, args.controller, result), out / f"{stem}.png")
            written.append(out / f"{stem}.png")
    except OSError as exc:
        raise UsageError(f"--out={args.out!r} cannot be written: {exc.strerror or exc}") from None
    print("wrote " + ", ".join(str(p) for p in written))
    return 0 if result.ok else 1
