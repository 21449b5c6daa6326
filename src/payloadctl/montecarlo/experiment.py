"""A whole Monte Carlo: several controllers over the same random variations, run in chunks."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

from .. import _validate as v
from ..feasibility import variation_load_and_feasibility
from ..simulation import BatchResult
from ..simulation.batch import submit_cases, worker_count
from .generate import RandomSpec, largest_payload, prepare_variations, variations
from .summary import concatenate, summarize
from .table import concatenate_tables, runs_table


@dataclass(frozen=True)
class MonteCarloResult:
    """Outcome of :func:`monte_carlo`, per controller short name.

    Parameters
    ----------
    batches : dict[str, BatchResult]
        All runs of each controller, in run order.
    tables : dict[str, dict]
        Per-run columns (:data:`payloadctl.montecarlo.table.COLUMNS`) of each controller.
    """

    batches: dict
    tables: dict

    def summaries(self, **bootstrap) -> dict[str, dict[str, float]]:
        """:func:`summarize` of each controller's batch, with its runs' feasibility (failure and infeasible rates)."""
        return {
            name: summarize(b, feasible=self.tables[name]["feasible"], **bootstrap) for name, b in self.batches.items()
        }


def monte_carlo(
    scenario,
    controllers: Sequence[str],
    runs: int,
    seed: int,
    spec: RandomSpec | None = None,
    chunk: int = 2000,
    threads: int | None = None,
    progress: Callable[[int], None] | None = None,
) -> MonteCarloResult:
    """Run the same ``runs`` random variations of ``scenario`` with each of ``controllers``.

    Run ``i`` is variation ``i`` of :func:`variations` with root ``seed`` for every controller (common random
    numbers), whatever ``chunk`` and ``threads`` are.

    Parameters
    ----------
    scenario : Scenario
        The base experiment.
    controllers : sequence of str
        Short names of the scenario's controllers.
    runs : int
        Random variations, >= 1.
    seed : int
        Root seed.
    spec : RandomSpec or None
        The distributions; default :meth:`RandomSpec.for_scenario`.
    chunk : int
        Runs per batch between progress calls (default 2000). Inside a batch the lanes of runs that diverged are
        refilled with other runs (see ``simulation.run_cases``), so a larger chunk wastes less: 2000 in place of 500
        took ``payloadctl montecarlo`` 4 to 12 % less time (BENCHMARKS.md, "Lanes regrouped inside a kernel call").
    threads : int or None
        Worker threads (default: all cores); the results do not depend on it.
    progress : callable or None
        Called as ``progress(n)`` after each chunk of ``n`` runs.

    Returns
    -------
    MonteCarloResult
        Every run of every controller, with per-run tables (load ratio, feasibility, failures, metrics).
    """
    v.positive_int("runs", runs)
    v.positive_int("chunk", chunk)
    for name in controllers:
        scenario.controller(name)  # raises for an unknown name before anything runs
    spec = RandomSpec.for_scenario(scenario) if spec is None else spec
    batches: dict[str, list[BatchResult]] = {c: [] for c in controllers}
    tables: dict[str, list[dict]] = {c: [] for c in controllers}

    def finish(chunk) -> None:
        start, n, var, largest, load, feasible, pending = chunk
        for name in controllers:
            res = pending[name].result()
            batches[name].append(res)
            tables[name].append(runs_table(name, res, var, largest, start, load, feasible))
            if progress is not None:
                progress(n)

    # the chunks are pipelined on one pool: chunk i + 1 is prepared and submitted while chunk i runs, so a thread
    # that finishes chunk i's last range takes chunk i + 1's first instead of waiting for the other threads
    workers = worker_count(threads)
    with ThreadPoolExecutor(max_workers=workers) as pool:
        previous = None
        for start in range(0, runs, chunk):
            n = min(chunk, runs - start)
            var = variations(scenario, n, seed, spec, start)
            largest = [largest_payload(x, scenario) for x in var]
            verdicts = [variation_load_and_feasibility(scenario, x) for x in var]
            load, feasible = [r for r, _ in verdicts], [f for _, f in verdicts]
            pending = {
                name: submit_cases(prepare_variations(scenario, name, var), pool, workers) for name in controllers
            }
            if previous is not None:
                finish(previous)
            previous = (start, n, var, largest, load, feasible, pending)
        finish(previous)
    return MonteCarloResult(
        batches={c: concatenate(b) for c, b in batches.items()},
        tables={c: concatenate_tables(t) for c, t in tables.items()},
    )
