"""The arm scenarios (``two_link_payload``, ``six_joint_payload``) under ``simulate``, ``montecarlo`` and ``compare``.

Each command hands a scenario name of :data:`payloadctl.arms.scenarios.CASES`, or an arm scenario file of one's own
(:mod:`payloadctl.arms.cycle_file`), to the function of the same name here; the options mean what they mean for
the one-joint scenarios, and those an arm scenario has no use for (``--parameter-spread``, ``--noise-std``,
``--objective`` other than ``iae``, ``--set`` under ``compare`` and ``tune``) are refused, never ignored. ``tune``
and ``compare --gains tuned`` work on the controllers' design knobs (``payloadctl.arms.tuning``).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np

from . import UsageError
from ._common import json_number, output_dir


def is_arm(name: str) -> bool:
    """Whether ``name`` is an arm scenario."""
    from ..arms.scenarios import is_arm as arm_scenario_name

    return arm_scenario_name(name)


def _controllers(text: str) -> list[str]:
    from ..arms.scenarios import ARM_CONTROLLERS

    if text.strip() == "all":
        return list(ARM_CONTROLLERS)
    names = [c.strip() for c in text.split(",") if c.strip()]
    if not names or len(set(names)) != len(names):
        raise UsageError(f"--controllers={text!r} is not allowed; allowed: all, or distinct names, e.g. smc,afc")
    for c in names:
        if c not in ARM_CONTROLLERS:
            raise UsageError(f"--controllers contains {c!r}; allowed for arm scenarios: {', '.join(ARM_CONTROLLERS)}")
    return names


def _overrides(name: str, controller: str, assignments):
    """The scenario with ``--set mass=KG``, ``duration=S`` and ``<controller>.<knob>=VALUE`` (a design knob of
    :class:`~payloadctl.arms.ArmDesign`, as ``tune`` writes them in best.toml)."""
    from ..arms.control import with_controller
    from ..arms.scenarios import arm_case, arm_controller, arm_scenario
    from ..arms.tuning import ArmFamily
    from ..laws import law

    design = ArmFamily(name).controller(controller)
    use = law(controller).arm
    # the knobs this law reads (its design space): another law's knob would be accepted and change nothing
    knobs = list(use.space) if use is not None and use.space else [f.name for f in dataclasses.fields(design)]
    allowed = "mass=KG, duration=S, " + ", ".join(f"{controller}.{k}=VALUE" for k in knobs)
    mass, duration = None, None
    changes: dict[str, float] = {}
    for a in assignments:
        key, sep, value = (p.strip() for p in a.partition("="))
        try:
            number = float(value)
        except ValueError:
            number = None
        knob = key.removeprefix(f"{controller}.") if key.startswith(f"{controller}.") else None
        if not sep or number is None or not (key in ("mass", "duration") or knob in knobs):
            raise UsageError(f"--set {a!r} is not allowed for an arm scenario; allowed: {allowed}")
        if key == "mass":
            mass = number
        elif key == "duration":
            duration = number
        elif knob is not None:  # always, by the check above (knob in knobs)
            changes[knob] = number
    try:
        out = arm_scenario(name, controller, mass)
        if changes:
            ctrl = arm_controller(controller, out.arm, arm_case(name), dataclasses.replace(design, **changes))
            out = with_controller(out, ctrl)
        return dataclasses.replace(out, duration=duration) if duration is not None else out
    except ValueError as exc:
        raise UsageError(f"--set: {exc}") from None


def _limit_share(torque: np.ndarray, limits) -> np.ndarray:
    """Per joint, the share of the samples the run reached (0 to 1) whose applied torque sat at its limit (N m):
    the applied torque is the law's clipped to the limit, so it equals the limit exactly there."""
    tau = torque[:-1]
    reached = np.all(np.isfinite(tau), axis=1)
    if not reached.any():
        return np.full(tau.shape[1], np.nan)
    at = np.abs(tau[reached]) >= np.asarray(limits, dtype=float)
    return at.mean(axis=0)


def _precompile(case: str, names: list[str], runs: int) -> None:
    """On a cold cache, the arm loops that batches of ``runs`` runs of the arm scenario ``case`` under the
    controllers ``names`` need, in parallel processes: one job per loop (controllers of one law class share it, so
    a loop is never compiled by two processes at once), a helper child for the shared callees when there is one.
    The shipped scenario stands for every run: the runs' gains, loads and poses do not change the loop's types."""
    from ..arms.scenarios import arm_scenario
    from ..simulation.warmup import arm, precompile

    jobs: dict = {}
    for name in names:
        scenario = arm_scenario(case, name)
        if scenario.controller.law not in jobs:
            jobs[scenario.controller.law] = [arm(scenario, name, runs)]
    precompile(list(jobs.values()))


def simulate(args) -> int:
    """One recorded run: metrics per joint and of the tool, printed and in JSON, and the figure."""
    from .._io import write_json
    from ..arms.control import simulate_arm
    from ..simulation.setup import status_message

    names = _controllers(args.controller)
    if len(names) != 1:
        raise UsageError(f"--controller={args.controller!r} is not allowed; allowed: one controller name")
    sc = _overrides(args.scenario, names[0], args.overrides)
    out = output_dir(args.out)
    _precompile(args.scenario, names, 1)
    run = simulate_arm(sc)
    res = run.result
    status = int(res.status[0])
    message = status_message(status, float(res.last[0]) * sc.sample_time, max_error=sc.max_error)
    print(f"{sc.name} / {names[0]}: {message}")
    from ..metrics import NAMES

    for j in range(sc.arm.dof):
        iae, emax, eff = (res.metrics[0, j, NAMES.index(k)] for k in ("iae", "max_abs_error", "control_effort"))
        print(f"  joint {j + 1}: iae {iae:.6g} rad, max|e| {emax:.6g} rad, effort {eff:.6g} N^2 m^2 s")
    print(f"  tool: max error {res.tool_max_error[0]:.6g} m, mean error {res.tool_mean_error[0]:.6g} m")
    share = _limit_share(run.torque, sc.arm.torque_limit)
    from ..simulation import INPUT_LIMIT_SHARE

    for pinned in np.flatnonzero(share > INPUT_LIMIT_SHARE).tolist():
        print(f"  warning: joint {pinned + 1} sat at its torque limit for {100 * share[pinned]:.1f} % of the "
              f"samples (more than {100 * INPUT_LIMIT_SHARE:g} %): the law has no authority left")  # fmt: skip
    stem = f"{sc.name}_{names[0]}"
    record = {
        "scenario": sc.name, "controller": names[0], "overrides": list(args.overrides), "ok": status == 0,
        "message": message,
        "joints": [{k: json_number(res.metrics[0, j, i]) for i, k in enumerate(NAMES)} for j in range(sc.arm.dof)],
        "tool_max_error": json_number(res.tool_max_error[0]), "tool_mean_error": json_number(res.tool_mean_error[0]),
        "torque_limit_share": [json_number(x) for x in share],
    }  # fmt: skip
    try:
        write_json(out / f"{stem}.json", record)
        written = [out / f"{stem}.json"]
        if not args.no_figure:
            from ..plotting.arm import arm_run_figure
            from ..plotting.paper import save

            save(arm_run_figure(run, f"{sc.name} / {names[0]}"), out / f"{stem}.png")
            written.append(out / f"{stem}.png")
    except OSError as exc:
        raise UsageError(f"--out={args.out!r} cannot be written: {exc.strerror or exc}") from None
    print("wrote " + ", ".join(str(p) for p in written))
    return 0 if status == 0 else 1


def _runs_table(name: str, scen, res, feas) -> dict:
    from ..metrics import NAMES

    table = {
        "controller": np.array([name] * len(scen)), "run": np.arange(len(scen)),
        "payload": np.array([max(s.payload.values) for s in scen]), "status": res.status.astype(np.int64),
        "feasible": np.asarray(feas, bool), "tool_max_error": res.tool_max_error,
        "tool_mean_error": res.tool_mean_error,
    }  # fmt: skip
    for j in range(res.metrics.shape[1]):
        for k in ("iae", "max_abs_error", "control_effort", "total_variation", "input_limit_share"):
            table[f"{k}_joint{j + 1}"] = res.metrics[:, j, NAMES.index(k)]
    return table


def _refuse(args, **allowed) -> None:
    for option, default in allowed.items():
        value = getattr(args, option, default)
        if value != default:
            if option == "overrides":  # argparse's destination of --set
                raise UsageError(
                    f"--set {' '.join(value)} is not allowed for the arm scenario {args.scenario!r} here; allowed: "
                    "none (simulate takes --set; tune takes the design knobs as its search space)"
                )
            flag = "--" + option.replace("_", "-")
            raise UsageError(
                f"{flag}={value!r} is not allowed for the arm scenario {args.scenario!r}; allowed: {default!r}"
            )


def montecarlo(args) -> int:
    """Random pick-and-place cycles per controller: the run table and a summary per controller."""
    from .._io import write_json
    from ..arms.control import run_arm_batch
    from ..arms.scenarios import feasible, random_arm_scenarios
    from ..montecarlo.table import concatenate_tables, write_table
    from ..tuning.compare import limit_cell

    _refuse(args, parameter_spread=None, noise_std=0.0)
    names = _controllers(args.controllers)
    out = output_dir(args.out)
    _precompile(args.scenario, names, args.runs)
    tables, summary = {}, {}
    for c in names:
        scen = random_arm_scenarios(args.scenario, c, args.runs, args.seed)
        feas = np.array([feasible(s) for s in scen])
        res, _ = run_arm_batch(scen, threads=args.threads)
        tables[c] = _runs_table(c, scen, res, feas)
        iae = res.column("iae").sum(axis=1)
        pinned = res.column("input_limit_share").max(axis=1)  # the joint that sits at its torque limit most
        ok = res.ok
        summary[c] = {
            "iae_sum_median": float(np.median(iae[ok])) if ok.any() else float("nan"),
            "input_limit_share_median": float(np.median(pinned[ok])) if ok.any() else float("nan"),
            "tool_mean_error_median": float(np.median(res.tool_mean_error[ok])) if ok.any() else float("nan"),
            "tool_max_error_p95": float(np.percentile(res.tool_max_error[ok], 95)) if ok.any() else float("nan"),
            "failure_rate": float((~ok & feas).mean()), "infeasible_rate": float((~feas).mean()),
        }  # fmt: skip
        s = summary[c]
        print(
            f"{c:<11} median IAE (sum over joints) {s['iae_sum_median']:.4g} rad, median tool error "
            f"{1e3 * s['tool_mean_error_median']:.4g} mm, p95 max tool error {1e3 * s['tool_max_error_p95']:.4g} mm, "
            f"at limit {limit_cell(s['input_limit_share_median'])}, failed {100 * s['failure_rate']:.1f} %, "
            f"infeasible {100 * s['infeasible_rate']:.1f} %"
        )
    try:
        written = [write_table(out / "runs", concatenate_tables(tables.values()), args.format)]
        meta = {"scenario": args.scenario, "controllers": names, "runs": args.runs, "seed": args.seed}
        write_json(out / "summary.json", {**meta, "summary": {c: {k: json_number(x) for k, x in s.items()}
                                                              for c, s in summary.items()}})  # fmt: skip
        written.append(out / "summary.json")
    except OSError as exc:
        raise UsageError(f"--out={args.out!r} cannot be written: {exc.strerror or exc}") from None
    print("wrote " + ", ".join(str(p) for p in written))
    return 0


def league_markdown(league, title: str) -> str:
    """The arm league table: the one-joint table's columns on the joints' summed IAE, and the tool's error ("at
    limit": the median share of the samples at which the joint that sits there most had its torque at its limit)."""
    from ..tuning.compare import limit_cell

    gains = {r["controller"]: r["gains"] for r in league.rows if r["gains"] != "shipped"}

    def f(x):
        return "n/a" if x != x else f"{x:.4g}"

    head = (
        "| rank | law | cost | median IAE, sum over joints [95 % CI] (rad) | CI overlaps | median tool error (mm) | "
        "effort (N^2 m^2 s) | TV of u (N m) | at limit | failed | infeasible |"
    )
    lines = [title, "", head, "|" + "---|" * 11]
    for r in league.rows:
        lines.append(
            f"| {r['rank']} | {r['controller']} | {f(r['cost'])} | {f(r['median'])} [{f(r['ci_low'])}, "
            f"{f(r['ci_high'])}] | {r['ties'] or '-'} | {f(1e3 * r['tool_mean_error_median'])} | "
            f"{f(r['control_effort_median'])} | {f(r['total_variation_median'])} | "
            f"{limit_cell(r['input_limit_share_median'])} | {100 * r['failed_rate']:.1f} % | "
            f"{100 * r['infeasible_rate']:.1f} % |"
        )
    for law, text in gains.items():
        lines.append(f"\n{law}: {text}")
    return "\n".join(lines) + "\n"


def _tuned(args, names: list[str]) -> tuple[dict, dict]:
    """Designs and their sources from ``--gains`` (paper: none, the shipped designs)."""
    if args.gains == "paper":
        return {}, {}
    from ..arms.tuning import ArmFamily
    from ._league import with_tuned_gains

    return with_tuned_gains(args.gains, args.scenario, names, ArmFamily(args.scenario).controller)


def compare(args) -> int:
    """The league table of the arm controllers on the same random cycles."""
    from .._io import write_text
    from ..arms.scenarios import compare_arms
    from ._league import league_csv

    _refuse(args, objective="iae", overrides=[])
    names = _controllers(args.controllers)
    designs, sources = _tuned(args, names)
    label = args.gains if args.gains in ("paper", "tuned") else Path(args.gains).name
    from ..arms.scenarios import arm_case

    out = output_dir(args.out or f"results/compare/{arm_case(args.scenario).name}_{label}")
    _precompile(args.scenario, names, args.runs)
    league = compare_arms(args.scenario, names, args.runs, args.seed, args.threads, designs, sources)
    kind = "shipped" if args.gains == "paper" else "tuned"
    title = f"{args.scenario}, {kind} gains: {args.runs} random pick-and-place cycles (seed {args.seed})"
    text = league_markdown(league, title)
    print(text, end="")
    try:
        write_text(out / "league.md", text)
        write_text(out / "league.csv", league_csv(league.rows, ("tool_mean_error_median",)))
    except OSError as exc:
        raise UsageError(f"--out={str(out)!r} cannot be written: {exc.strerror or exc}") from None
    print(f"wrote {out / 'league.md'}, {out / 'league.csv'}")
    return 0
