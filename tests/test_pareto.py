"""Multi-objective tuning: the front is the non-dominated feasible trials, each objective is the single-objective
cost of its metric, resume and Dask give the same study, compare --budget picks the best point within the budget,
bad input is one line with exit code 2, and the fronts figure draws every law."""

import csv
import math

import numpy as np
import pytest

pytest.importorskip("optuna")

from payloadctl import registry  # noqa: E402
from payloadctl.cli import main  # noqa: E402
from payloadctl.tuning import TuneConfig, make_problem, tune  # noqa: E402
from payloadctl.tuning import _asktell as asktell  # noqa: E402
from payloadctl.tuning.objective import evaluate  # noqa: E402
from payloadctl.tuning.pareto import ParetoConfig, check_objectives, parse_bound, tune_pareto  # noqa: E402
from payloadctl.tuning.pareto_output import find_fronts, read_front, within_budget, write_front  # noqa: E402

SHORT = ["duration=2"]
ARGS = ["--scenario", "paper_va", "--runs", "3", "--seed", "4", "--set", SHORT[0], "--no-progress"]
TRIALS = 16


def _scenario():
    return registry.resolve_sets(registry.scenario("paper_va"), SHORT)


def _config(trials=TRIALS, controller="smc", **kw):
    kw.setdefault("constraints", (("total_variation", 0.1),))
    return ParetoConfig(_scenario(), controller, trials=trials, runs=3, seed=4, population=4, **kw)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("pareto")
    return tune_pareto(_config(), out)


def _dominates(a, b) -> bool:
    return all(x <= y for x, y in zip(a, b, strict=True)) and any(x < y for x, y in zip(a, b, strict=True))


def test_the_front_is_every_non_dominated_trial_within_the_constraints(study):
    done = [t for t in study.trials if t.values is not None]
    ok = [t for t in done if all(x <= 0 for x in t.user_attrs["constraints"].values())]
    expected = sorted(t.number for t in ok if not any(_dominates(o.values, t.values) for o in ok))
    assert sorted(r["trial"] for r in study.front) == expected
    assert len(ok) < len(done)  # the bound on total_variation excluded trials: the test sees the constraint
    assert all(r["total_variation"] <= 0.1 and r["failed"] == 0 for r in study.front)
    assert study.trials[0].user_attrs["paper"] and study.paper["trial"] == 0
    assert len(study.trials) == TRIALS == study.computed


def test_each_objective_is_the_single_objective_cost_of_its_metric(study):
    space = _config().resolved_space()
    gains = {k: study.front[0][k] for k in space}
    for name in ("iae", "total_variation"):
        cost = evaluate(make_problem(_scenario(), "smc", 3, 4, name), gains)["cost"]
        assert study.front[0][name] == cost
        held = evaluate(make_problem(_scenario(), "smc", 3, 5, name), gains)["cost"]
        assert study.front[0][f"heldout_{name}"] == held


def test_resume_equals_the_uninterrupted_study(study, tmp_path):
    tune_pareto(_config(trials=9), tmp_path)
    longer = tune_pareto(_config(), tmp_path, resume=True)
    assert longer.computed == TRIALS - 9
    assert [t.params for t in longer.trials] == [t.params for t in study.trials]
    assert [t.values for t in longer.trials] == [t.values for t in study.trials]
    assert longer.front == study.front


def test_a_changed_configuration_on_resume_is_refused(study, tmp_path):
    tune_pareto(_config(trials=2), tmp_path)
    with pytest.raises(ValueError, match="changed configuration"):
        tune_pareto(_config(trials=3, objectives=("iae", "control_effort")), tmp_path, resume=True)


def test_front_files_round_trip(study, tmp_path):
    paths = write_front(tmp_path, study)
    meta, rows = read_front(paths[1])
    assert rows == study.front and meta["objectives"] == ["iae", "total_variation"] and meta["batch"] == 1
    with open(paths[0], newline="") as fh:
        head = next(csv.reader(fh))
    assert head[:4] == ["trial", "gain", "boundary_layer", "surface_slope"] and "heldout_iae" in head
    assert set(find_fronts(tmp_path, "paper_va")) == {"smc"} and find_fronts(tmp_path, "paper_vb") == {}


def test_within_budget_is_the_least_objective_among_the_points_inside():
    rows = [{"trial": 1, "iae": 0.1, "tv": 1.0}, {"trial": 2, "iae": 0.2, "tv": 0.5},
            {"trial": 3, "iae": 0.05, "tv": 3.0}, {"trial": 4, "iae": 0.3, "tv": 0.1}]  # fmt: skip
    assert within_budget(rows, "iae", {"tv": 1.0})["trial"] == 1
    assert within_budget(rows, "iae", {"tv": 0.6})["trial"] == 2
    assert within_budget(rows, "iae", {"tv": 10.0})["trial"] == 3
    assert within_budget(rows, "iae", {"tv": 0.01}) is None
    assert within_budget(rows, "tv", {"iae": 0.2})["trial"] == 2


def _ordered_dask(config_fn, runner, n_workers: int, folder):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=False,
                                 dashboard_address=":0") as cluster,
        distributed.Client(cluster, set_as_default=False) as client,
    ):  # fmt: skip
        return runner(config_fn(), folder, scheduler=client)


def test_nsga2_on_dask_is_the_local_study(study, tmp_path):
    """NSGA-II's batch is its generation, asked whole and told in trial order: the distributed study is the local
    one, trial by trial, whatever order the tasks finished in."""
    report = _ordered_dask(_config, tune_pareto, 2, tmp_path)
    assert report.batch == 4
    assert [t.params for t in report.trials] == [t.params for t in study.trials]
    assert [t.values for t in report.trials] == [t.values for t in study.trials]
    assert report.front == study.front


def _cmaes(trials=16):
    return TuneConfig(_scenario(), "smc", trials=trials, runs=3, seed=4)


def test_a_distributed_single_objective_study_is_reproducible_from_its_seed(tmp_path):
    """CMA-ES's batch is its generation (7 trials for 3 gains), so the study is the same on one worker and on
    two; a study stopped inside a batch and resumed is the uninterrupted one; the batch is in best.toml."""
    from payloadctl.tuning.output import best_toml

    two = _ordered_dask(_cmaes, tune, 2, tmp_path / "two")
    one = _ordered_dask(_cmaes, tune, 1, tmp_path / "one")
    assert two.batch == one.batch == 7
    assert [t.params for t in two.trials] == [t.params for t in one.trials]
    assert [t.value for t in two.trials] == [t.value for t in one.trials]
    assert [t.user_attrs["history"] for t in two.trials] == [asktell.history(i, 7) for i in range(16)]
    _ordered_dask(lambda: _cmaes(trials=11), tune, 2, tmp_path / "stopped")
    resumed = _ordered_dask(_cmaes, lambda c, f, scheduler: tune(c, f, resume=True, scheduler=scheduler), 2,
                            tmp_path / "stopped")  # fmt: skip
    assert [t.params for t in resumed.trials] == [t.params for t in two.trials]
    assert "batch = 7" in best_toml(two) and "batch" not in best_toml(tune(_cmaes(trials=3), tmp_path / "local"))


def test_history_and_batch_end():
    assert [asktell.history(i, 3) for i in range(8)] == [0, 1, 1, 1, 4, 4, 4, 7]
    assert [asktell.batch_end(i, 3) for i in range(8)] == [1, 4, 4, 4, 7, 7, 7, 10]
    assert [asktell.history(i, 1) for i in range(5)] == list(range(5))


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("payloadctl: error: "), err
    return err


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--objectives", "iae,iae"], "repeats 'iae'; allowed: each metric once"),
        (["--objectives", "iae,wobble"], "'wobble' is not a metric; allowed: max_abs_error"),
        (["--objectives", "iae,total_variation,control_effort,max_abs_error"], "has 4 metrics; allowed: 2 or 3"),
        (["--objectives", "iae"], "has 1 metrics; allowed: 2 or 3"),
        (["--objectives", "iae,"], "allowed: two or three metric names"),
        (["--objectives", "iae,total_variation", "--constraint", "total_variation<=-1"],
         "total_variation<=-1 is not allowed; allowed: a finite number >= 0"),
        (["--objectives", "iae,total_variation", "--constraint", "wobble<=1"], "'wobble' is not a metric"),
        (["--objectives", "iae,total_variation", "--constraint", "failed<=2"], "allowed: [0, 1]"),
        (["--objectives", "iae,total_variation", "--constraint", "iae<=1", "--constraint", "iae<=2"], "twice"),
        (["--objectives", "iae,total_variation", "--sampler", "cmaes"], "--sampler='cmaes' with --objectives"),
        (["--objectives", "iae,total_variation", "--objective", "iae"], "one of the two"),
        (["--objectives", "iae,total_variation", "--population", "1"], "--population=1 is not allowed"),
        (["--constraint", "iae<=1"], "without --objectives"),
        (["--population", "10"], "--population=10 is not allowed without --objectives"),
    ],
)  # fmt: skip
def test_bad_objectives_and_constraints_are_one_line_errors(capsys, tmp_path, extra, message):
    err = _error(capsys, ["tune", *ARGS, "--controller", "smc", "--out", str(tmp_path / "s"), *extra])
    assert message in err, err
    assert not (tmp_path / "s" / "study.db").exists()


def test_check_objectives_and_parse_bound():
    assert check_objectives(["iae", "end_error", "total_variation"]) == ("iae", "end_error", "total_variation")
    assert parse_bound("total_variation<=2.5") == ("total_variation", 2.5)
    assert parse_bound("control_effort=3", "--budget") == ("control_effort", 3.0)
    with pytest.raises(ValueError, match="'failed' is not a metric"):
        parse_bound("failed=0.1", "--budget")  # a budget is on a metric only


@pytest.fixture(scope="module")
def fronts(tmp_path_factory, study):
    """A folder of two laws' fronts as tune --objectives writes them (sub-folders)."""
    root = tmp_path_factory.mktemp("fronts")
    for law in ("smc", "afc"):
        out = root / law
        assert main(["tune", *ARGS, "--controller", law, "--objectives", "iae,total_variation", "--trials", "12",
                     "--population", "4", "--out", str(out)]) == 0  # fmt: skip
        assert (out / "pareto.csv").exists() and (out / "pareto.png").exists() and (out / "pareto.toml").exists()
    return root


def test_compare_with_a_budget_ranks_each_law_at_its_best_point_within_it(fronts, tmp_path, capsys):
    fr = {law: read_front(fronts / law / "pareto.toml")[1] for law in ("smc", "afc")}
    # a budget between the two laws' smallest total variations: smc has points inside, afc none
    least = {law: min(r["total_variation"] for r in rows) for law, rows in fr.items()}
    assert least["smc"] < least["afc"]
    budget = (least["smc"] + least["afc"]) / 2
    out = tmp_path / "c"
    argv = ["compare", "--scenario", "paper_va", "--set", SHORT[0], "--runs", "4", "--out", str(out),
            "--budget", f"total_variation={budget!r}", "--fronts", str(fronts)]  # fmt: skip
    assert main(argv) == 0
    text = capsys.readouterr().out
    assert "afc: no point" in text and "Left out (no point of the front within the budget): afc." in text
    with open(out / "league.csv", newline="") as fh:
        rows = list(csv.DictReader(fh))
    assert [r["controller"] for r in rows] == ["smc"]
    pick = within_budget(fr["smc"], "iae", {"total_variation": budget})
    assert rows[0]["gains"].startswith(f"pareto trial {pick['trial']} ")
    assert float(rows[0]["training_total_variation"]) == pick["total_variation"] <= budget
    assert {"ci_low", "ci_high", "failed_rate", "infeasible_rate", "league_total_variation"} <= set(rows[0])
    assert (out / "fronts.png").exists()
    both = tmp_path / "both"
    assert main([*argv[:-4], "--out", str(both), "--budget", "total_variation=1e9", "--fronts", str(fronts)]) == 0
    with open(both / "league.csv", newline="") as fh:
        assert {r["controller"] for r in csv.DictReader(fh)} == {"smc", "afc"}


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--budget", "wobble=1"], "--budget 'wobble=1': 'wobble' is not a metric; allowed: max_abs_error"),
        (["--budget", "total_variation=-1"], "--budget total_variation=-1 is not allowed; allowed: a finite number"),
        (["--budget", "total_variation=nan"], "is not allowed; allowed: a finite number >= 0"),
        (["--budget", "total_variation"], "allowed: METRIC=BOUND"),
        (["--budget", "control_effort=1"], "no front of any law"),
        (["--budget", "total_variation=0"], "no law has a point of its front within it"),
        (["--budget", "total_variation=1", "--gains", "tuned"], "--gains='tuned' with --budget"),
        (["--budget", "total_variation=1", "--budget", "total_variation=2"], "twice"),
    ],
)  # fmt: skip
def test_bad_budgets_are_one_line_errors(fronts, capsys, tmp_path, extra, message):
    argv = ["compare", "--scenario", "paper_va", "--set", SHORT[0], "--runs", "2", "--out", str(tmp_path / "c"),
            "--fronts", str(fronts), *extra]  # fmt: skip
    assert message in _error(capsys, argv)


def test_the_fronts_figure_draws_every_law_on_one_axes(study):
    import matplotlib

    matplotlib.use("Agg")
    from payloadctl.plotting.pareto import pareto_fronts

    other = [{**r, "iae": 2 * r["iae"]} for r in study.front]
    fig = pareto_fronts({"smc": study.front, "twice": other}, "total_variation", "iae",
                        budgets={"total_variation": 0.08}, chosen={"smc": study.front[0]},
                        papers={"smc": study.paper})  # fmt: skip
    [ax] = fig.axes
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    n = len({(r["total_variation"], r["iae"]) for r in study.front})  # distinct points
    assert labels == [f"smc ({n} points)", f"twice ({n} points)", "budget total_variation = 0.08"]
    assert ax.get_xscale() == ax.get_yscale() == "log"
    assert ax.get_xlabel().startswith("total variation") and ax.get_ylabel().startswith("IAE")
    dots = [c for c in ax.collections if len(c.get_offsets()) == n]
    ys = sorted(float(np.sum(c.get_offsets()[:, 1])) for c in dots)
    assert len(dots) == 2 and math.isclose(ys[1], 2 * ys[0])
    vlines = [ln for ln in ax.get_lines() if list(ln.get_xdata()) == [0.08, 0.08]]
    assert len(vlines) == 1


def test_only_trials_told_in_trial_order_are_replayed():
    import optuna

    def trials(histories, ordered):
        out = []
        for i, h in enumerate(histories):
            attrs = {"ask": i, "history": h, **({asktell.ORDERED: True} if ordered else {})}
            t = optuna.trial.create_trial(value=1.0, user_attrs=attrs)
            t.number = i
            out.append(t)
        return out

    assert asktell.replayable(trials([0, 1, 2, 3], ordered=False))  # sequential
    assert asktell.replayable(trials([0, 1, 1, 1, 4], ordered=True))  # ordered batches of 3
    assert not asktell.replayable(trials([0, 1, 1, 1, 4], ordered=False))  # told as they came (older Dask studies)
    assert not asktell.replayable(trials([0, 1, 2, 1], ordered=True))  # a history that goes back


def test_multi_objective_tpe_with_three_objectives(tmp_path):
    config = _config(trials=8, sampler="tpe", objectives=("iae", "total_variation", "control_effort"),
                     constraints=(("failed", 0.5),))  # fmt: skip
    report = tune_pareto(config, tmp_path)
    assert len(report.trials) == 8 and all(len(t.values) == 3 for t in report.trials if t.values is not None)
    assert report.front and all({"control_effort", "heldout_control_effort"} <= set(r) for r in report.front)
    again = tune_pareto(config, tmp_path / "again")
    assert [t.params for t in again.trials] == [t.params for t in report.trials]


def test_objectives_and_budgets_on_an_arm_scenario_are_refused(capsys, tmp_path):
    err = _error(capsys, ["tune", "--scenario", "two_link_payload", "--controller", "pid", "--objectives",
                          "iae,total_variation", "--out", str(tmp_path / "t")])  # fmt: skip
    assert "--objectives is not allowed for the arm scenario 'two_link_payload'" in err
    err = _error(capsys, ["compare", "--scenario", "two_link_payload", "--budget", "total_variation=1",
                          "--out", str(tmp_path / "c")])  # fmt: skip
    assert "--budget is not allowed for the arm scenario 'two_link_payload'" in err
