"""Files of a tuning study: ``best.toml`` (the best gains), ``trials.parquet`` (or ``.csv``) and their readers.

``best.toml`` spells the best gains twice: as top-level ``<controller>.<field> = value`` lines, the keys of
``payloadctl simulate --set`` (``smc.gain = 12.5`` is ``--set smc.gain=12.5``), and as a ``[controller]`` table,
the fixed settings of a sweep file. Its ``[tune]`` table records the study (scenario, controller, runs, seed,
objective, training and held-out costs of the best and of the paper's gains).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import numpy as np

from .._io import write_text
from ..montecarlo.table import write_table
from .spaces import mirror

BEST = "best.toml"
TRIALS = "trials"
SCORE_COLUMNS = ("cost", "median", "feasible", "failed", "infeasible", "infeasible_diverged", "invalid")


def _toml_value(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, int | np.integer):
        return str(int(x))
    if isinstance(x, float | np.floating):
        x = float(x)
        return "nan" if math.isnan(x) else ("inf" if x == math.inf else ("-inf" if x == -math.inf else repr(x)))
    return '"' + str(x).replace("\\", "\\\\").replace('"', '\\"') + '"'


def best_toml(report) -> str:
    """The text of ``best.toml`` for a :class:`~payloadctl.tuning.study.TuneReport`."""
    c = report.config
    name = c.controller
    sets = " ".join(f"--set {name}.{k}={_toml_value(x)}" for k, x in report.best_params.items())
    lines = [
        f"# payloadctl tune: best gains of {name!r} on {c.scenario.name!r}, "
        f"{len(report.trials)} trials of {c.runs} runs",
        f"# simulate: payloadctl simulate --scenario {c.scenario.name} --controller {name} {sets}",
        "# [controller] is the same gains as a sweep file's [controller] table",
        *(f"{name}.{k} = {_toml_value(x)}" for k, x in report.best_params.items()),
        "",
        "[controller]",
        *(f"{k} = {_toml_value(x)}" for k, x in report.best_params.items()),
        "",
        "[tune]",
    ]
    meta = {
        "scenario": c.scenario.name,
        "controller": name,
        "trials": len(report.trials),
        "runs": c.runs,
        "seed": c.seed,
        "heldout_seed": c.seed + 1,
        "objective": c.objective,
        "penalty": c.penalty,
        "sampler": c.sampler,
        "cost": report.best_cost,
        "heldout_cost": report.heldout_best["cost"],
        "paper_cost": report.paper_cost,
        "paper_heldout_cost": report.heldout_paper["cost"],
    }
    batch = getattr(report, "batch", 1)
    if batch > 1:  # a distributed study (payloadctl.tuning._asktell): the batch determines it with the seed
        lines.insert(3, f"# trials asked in batches of {batch} after the first, told in trial order: the study is "
                        "reproducible from its seed and batch")  # fmt: skip
        meta["batch"] = batch
    lines += [f"{k} = {_toml_value(x)}" for k, x in meta.items()]
    return "\n".join(lines) + "\n"


def read_best(path) -> tuple[str, str, dict[str, float], dict]:
    """``(scenario, controller, gains, tune table)`` from a ``best.toml``; ValueError naming the file otherwise."""
    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text())
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ValueError(f"--gains file {str(path)!r} cannot be read: {exc}; allowed: a best.toml of tune") from None
    meta, gains = doc.get("tune"), doc.get("controller")
    if not isinstance(meta, dict) or not isinstance(gains, dict) or "scenario" not in meta or "controller" not in meta:
        raise ValueError(
            f"--gains file {str(path)!r} has no [tune] and [controller] tables; allowed: a best.toml of tune"
        )
    bad = [k for k, x in gains.items() if isinstance(x, bool) or not isinstance(x, int | float)]
    if bad:
        raise ValueError(f"--gains file {str(path)!r}: [controller] {bad[0]} is not a number; allowed: numbers")
    return str(meta["scenario"]), str(meta["controller"]), {k: float(x) for k, x in gains.items()}, meta


def trials_table(report) -> dict[str, np.ndarray]:
    """One row per stored trial: number, state, the swept fields, the score columns and the best cost so far."""
    trials = report.trials
    names = list(report.best_params)
    space = report.config.resolved_space()
    table: dict[str, np.ndarray] = {
        "trial": np.arange(len(trials), dtype=np.int64),
        "state": np.array([t.state.name for t in trials], dtype=object),
        "paper": np.array([bool(t.user_attrs.get("paper", False)) for t in trials]),
    }
    for k in names:
        table[k] = np.array([mirror(space, t.params).get(k, math.nan) for t in trials])  # the field values
    for k in SCORE_COLUMNS:
        table[k] = np.array([_float(t.user_attrs.get("score", {}).get(k)) for t in trials])
    cost = np.where(np.isfinite(table["cost"]), table["cost"], np.inf)
    table["best_so_far"] = np.minimum.accumulate(cost) if cost.size else cost
    return table


def _float(x) -> float:
    return math.nan if x is None else float(x)


def write_trials(folder, report, fmt: str | None = None) -> Path:
    """Write :func:`trials_table` as ``trials.parquet`` (pyarrow) or ``trials.csv``; the path."""
    table = trials_table(report)
    table["paper"] = table["paper"].astype(np.int64)  # 0/1: one column type in Parquet and CSV
    return write_table(Path(folder) / TRIALS, table, fmt)


def write_best(folder, report) -> Path:
    """Write ``best.toml`` atomically; the path."""
    path = Path(folder) / BEST
    write_text(path, best_toml(report))
    return path
