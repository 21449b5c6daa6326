"""Tuning: the cost against hand-computed batches, a study killed by SIGKILL resumes to the uninterrupted one,
configuration checks as one-line errors, best.toml in the formats of --set and of sweeps."""

import contextlib
import dataclasses
import math
import re
import signal
import sqlite3
import subprocess
import sys
import tomllib

import numpy as np
import pytest

pytest.importorskip("optuna")

import payloadctl.tuning.study as tuning_study  # noqa: E402
from payloadctl import registry  # noqa: E402
from payloadctl.cli import main  # noqa: E402
from payloadctl.montecarlo import run_variations  # noqa: E402
from payloadctl.simulation import BatchResult  # noqa: E402
from payloadctl.sweep._fields import coerce, section_kinds  # noqa: E402
from payloadctl.tuning import Range, TuneConfig, make_problem, search_space, tune  # noqa: E402
from payloadctl.tuning.objective import Problem, controller_with, run_trial, score  # noqa: E402
from payloadctl.tuning.output import read_best, trials_table  # noqa: E402

TRIALS = 24
SHORT = ["duration=2"]
ARGS = ["--scenario", "paper_va", "--controller", "smc", "--runs", "3", "--seed", "4", "--set", SHORT[0]]


def _scenario():
    return registry.resolve_sets(registry.scenario("paper_va"), SHORT)


def _config(trials=TRIALS, **kw):
    return TuneConfig(_scenario(), "smc", trials=trials, runs=3, seed=4, **kw)


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory):
    out = tmp_path_factory.mktemp("uninterrupted")
    return tune(_config(), out)


def _batch(values, status):
    metrics = np.full((len(values), 6), np.nan)
    metrics[:, 1] = values
    status = np.asarray(status, dtype=np.int64)
    return BatchResult(metrics, status, np.where(status == 0, np.nan, 1.0), np.zeros((len(values), 0)))


def test_cost_is_the_median_of_completed_feasible_runs_plus_the_penalty_rate():
    problem = Problem(_scenario(), "smc", runs=({},) * 6, feasible=(True, True, True, True, False, False), penalty=0.5)
    # runs 0-2 completed (0.1, 0.3, 0.2), run 3 failed (feasible), run 4 diverged (infeasible), run 5 completed with
    # a tiny error but infeasible: both infeasible runs are left out
    s = score(problem, _batch([0.1, 0.3, 0.2, np.nan, np.nan, 1e-9], [0, 0, 0, 2, 2, 0]))
    assert s["median"] == pytest.approx(0.2)
    assert s["cost"] == pytest.approx(0.2 + 0.5 * 1 / 4)
    assert (s["feasible"], s["failed"], s["infeasible"], s["infeasible_diverged"]) == (4, 1, 2, 1)
    everything_failed = score(problem, _batch([np.nan] * 6, [2] * 6))
    assert everything_failed["cost"] == pytest.approx(0.5 + 0.5)


def test_a_trial_runs_the_scenarios_law_with_its_gains_bitwise(uninterrupted):
    problem = make_problem(_scenario(), "smc", 3, 4)
    gains = {"gain": 0.3, "boundary_layer": 2.0, "surface_slope": 7.0}
    controller = controller_with(problem, gains)
    direct = run_variations(_scenario().with_controller("smc", controller), "smc", list(problem.runs))
    from payloadctl.tuning.objective import _packed

    assert _packed(problem) is not None, "simulation.setup.Case changed: review the swap in tuning/objective.py"
    fast = run_trial(problem, controller)
    np.testing.assert_array_equal(fast.metrics, direct.metrics)
    np.testing.assert_array_equal(fast.status, direct.status)
    afc = make_problem(_scenario(), "afc", 2, 4)
    c = dataclasses.replace(_scenario().controller("afc"), learning_rate_f=300.0)
    np.testing.assert_array_equal(
        run_trial(afc, c).metrics,
        run_variations(_scenario().with_controller("afc", c), "afc", list(afc.runs)).metrics,
    )


def test_the_paper_gains_are_the_first_trial_and_the_best_is_no_worse(uninterrupted):
    r = uninterrupted
    first = r.trials[0]
    assert first.user_attrs["paper"] and first.params == {"gain": 10.0, "boundary_layer": 10.0, "surface_slope": 10.0}
    assert len(r.trials) == TRIALS and r.computed == TRIALS
    assert r.best_cost <= r.paper_cost == first.value
    assert r.best_cost == min(t.value for t in r.trials)
    table = trials_table(r)
    assert np.all(np.diff(table["best_so_far"]) <= 0) and table["best_so_far"][-1] == r.best_cost
    assert math.isfinite(r.heldout_best["cost"]) and math.isfinite(r.heldout_paper["cost"])


def _stored(out) -> int:
    path = out / "study.db"
    if not path.exists():
        return 0
    with contextlib.closing(sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=10)) as con:
        try:
            return con.execute("SELECT COUNT(*) FROM trials").fetchone()[0]
        except sqlite3.OperationalError:  # tables not created yet
            return 0


# The child of the SIGKILL test: `payloadctl tune` whose store write and evaluation are wrapped so that, at the
# kill point, it prints one line and blocks (reading stdin) until the test kills it. The test waits for that line
# (a blocking read: the event), never for a time.
_KILL_CHILD = r"""
import sys

import payloadctl.tuning.study as study
from payloadctl.cli import main

k, where, argv = int(sys.argv[1]), sys.argv[2], sys.argv[3:]
add_finished, evaluate = study.add_finished, study.evaluate
stored = [0]


def block(line):
    print(line, flush=True)
    sys.stdin.read()  # until the test kills this process; EOF only if the test has gone
    raise SystemExit(f"stdin closed at the kill point ({line})")


def add_finished_then_block(store, frozen):
    add_finished(store, frozen)  # one transaction: committed once it returns
    stored[0] += 1
    if where == "stored" and stored[0] == k:
        block(f"trial {k} stored")


def evaluate_then_block(*args, **kwargs):
    result = evaluate(*args, **kwargs)
    if where == "evaluating" and stored[0] == k:
        block(f"trial {k + 1} evaluated, not stored")
    return result


study.add_finished, study.evaluate = add_finished_then_block, evaluate_then_block
sys.exit(main(argv))
"""
_KILL_RNG = np.random.default_rng(20240611)  # seeded: the same kill points on every run (k is in the test id)
KILLS = [(where, int(_KILL_RNG.integers(1, TRIALS // 2))) for where in ("stored", "evaluating")]


@pytest.mark.parametrize(("where", "k"), KILLS, ids=[f"{where}-k{k}" for where, k in KILLS])
def test_sigkill_at_a_kill_point_then_resume_equals_the_uninterrupted_study(uninterrupted, tmp_path, where, k):
    """SIGKILL right after the k-th trial is stored, or while trial k + 1 is evaluated (computed, not stored):
    the store holds exactly k trials, and the resumed study is the uninterrupted one."""
    out = tmp_path / "study"
    argv = ["tune", *ARGS, "--trials", str(TRIALS), "--out", str(out), "--no-progress", "--no-figure"]
    expected = f"trial {k} stored" if where == "stored" else f"trial {k + 1} evaluated, not stored"
    with open(tmp_path / "stderr.txt", "w+b") as stderr:  # a file, not a pipe: the child never blocks writing it
        proc = subprocess.Popen([sys.executable, "-c", _KILL_CHILD, str(k), where, *argv],
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=stderr)  # fmt: skip
        try:
            line = proc.stdout.readline().decode()  # blocks until the child is at its kill point, or EOF if it died
        finally:
            proc.kill()  # SIGKILL, at the kill point (a child that has already ended is not signalled)
            proc.stdin.close()
            proc.wait()
            proc.stdout.close()
        stderr.seek(0)
        err = stderr.read().decode()
    assert line == expected + "\n", f"the child did not reach its kill point; stdout {line!r}, stderr:\n{err}"
    assert proc.returncode == -signal.SIGKILL, err
    killed_at = _stored(out)
    assert killed_at == k and k <= killed_at < TRIALS
    assert main(["tune", *ARGS, "--trials", str(TRIALS), "--out", str(out), "--resume", "--no-progress"]) == 0
    report = tune(_config(), out, resume=True)  # already complete: nothing is computed
    assert report.computed == 0
    assert len(report.trials) == TRIALS  # none lost, none counted twice
    assert [t.params for t in report.trials] == [t.params for t in uninterrupted.trials]
    assert [t.value for t in report.trials] == [t.value for t in uninterrupted.trials]
    assert report.best_cost == uninterrupted.best_cost
    assert (out / "history.png").exists() and (out / "best.toml").exists()


def test_more_trials_on_resume_extend_the_study(uninterrupted, tmp_path):
    tune(_config(trials=5), tmp_path)
    longer = tune(_config(trials=8), tmp_path, resume=True)
    assert longer.computed == 3
    assert [t.params for t in longer.trials] == [t.params for t in uninterrupted.trials[:8]]


def _error(capsys, argv) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("payloadctl: error: "), err
    return err


def test_changed_configuration_on_resume_is_refused(tmp_path, capsys):
    out = str(tmp_path / "s")
    assert main(["tune", *ARGS, "--trials", "2", "--out", out, "--no-progress", "--no-figure"]) == 0
    capsys.readouterr()
    err = _error(capsys, ["tune", *ARGS[:5], "4", *ARGS[6:], "--trials", "3", "--out", out, "--resume"])
    assert "changed configuration" in err and "runs=3 -> 4" in err
    err = _error(capsys, ["tune", *ARGS, "--objective", "max_abs_error", "--trials", "3", "--out", out, "--resume"])
    assert "objective='iae' -> 'max_abs_error'" in err
    err = _error(capsys, ["tune", *ARGS, "--space", "gain=0.01,20,log", "--space", "boundary_layer=1,20",
                          "--trials", "3", "--out", out, "--resume"])  # fmt: skip
    assert "space=" in err
    err = _error(capsys, ["tune", *ARGS[:-1], "duration=3", "--trials", "3", "--out", out, "--resume"])
    assert "scenario_digest" in err
    err = _error(capsys, ["tune", *ARGS, "--trials", "3", "--out", out])  # no --resume on an existing study
    assert "already holds a study" in err


NOT_A_STUDY = {
    "text": "file is not a database",
    "truncated": "database disk image is malformed",
    "empty": "file is empty",
    "foreign-sqlite": "it has no Optuna tables",
    "another-optuna-study": "it holds no study named 'payloadctl-tune'",
}


def _not_a_study(kind: str, tmp_path, uninterrupted) -> bytes:
    """The bytes of a study.db that is not a study of payloadctl tune."""
    if kind == "text":
        return b"trials = 24\nbest = 0.0012\n"
    if kind == "empty":
        return b""
    whole = tmp_path / "whole.db"
    if kind == "truncated":  # the first half of a real study, its WAL copied in (SQLite's backup)
        study = f"file:{uninterrupted.folder / 'study.db'}?mode=ro"
        with (
            contextlib.closing(sqlite3.connect(study, uri=True)) as src,
            contextlib.closing(sqlite3.connect(whole)) as dst,
        ):
            src.backup(dst)
        data = whole.read_bytes()
        return data[: len(data) // 2]
    if kind == "foreign-sqlite":
        with contextlib.closing(sqlite3.connect(whole)) as con:
            con.execute("CREATE TABLE runs (name TEXT)")
            con.execute("INSERT INTO runs VALUES ('x')")
            con.commit()
    else:
        import optuna

        optuna.create_study(storage=f"sqlite:///{whole}", study_name="someone-else")
    return whole.read_bytes()


@pytest.mark.parametrize("kind", list(NOT_A_STUDY))
def test_resume_of_a_study_db_that_is_not_a_study_is_one_line_and_leaves_it_unchanged(
    uninterrupted, tmp_path, capsys, monkeypatch, kind
):
    """Refused before any work starts (no scenario is drawn), from the command line and from Python, with the file
    byte for byte as it was and nothing left beside it."""
    data = _not_a_study(kind, tmp_path, uninterrupted)
    out = tmp_path / "s"
    out.mkdir()
    path = out / "study.db"
    path.write_bytes(data)
    monkeypatch.setattr(tuning_study, "make_problem", lambda *a, **kw: pytest.fail("work started"))
    message = f"{path} is not a payloadctl study database ({NOT_A_STUDY[kind]}"
    allowed = "; allowed: a study.db written by payloadctl tune, or a new --out folder"
    err = _error(capsys, ["tune", *ARGS, "--trials", "3", "--out", str(out), "--resume", "--no-progress"])
    assert err.startswith(f"payloadctl: error: {message}") and err.endswith(f"){allowed}\n"), err
    assert path.read_bytes() == data
    with pytest.raises(ValueError, match=re.escape(message)) as raised:
        tune(_config(), out, resume=True)
    assert str(raised.value).endswith(allowed) and f"payloadctl: error: {raised.value}\n" == err
    assert path.read_bytes() == data
    assert sorted(p.name for p in out.iterdir()) == [".lock", "study.db"]  # no -wal, -shm, or output


@pytest.mark.parametrize(
    ("extra", "message"),
    [
        (["--objective", "itae"], "objective='itae' is not known; allowed: max_abs_error, iae"),
        (["--space", "gain=5,1"], "space smc.gain=[5.0, 1.0] is not allowed; allowed: low < high"),
        (["--space", "gain=-1,10,log", "--space", "slope=1,2"], "allowed: low > 0"),
        (["--space", "spring=1,2", "--space", "gain=1,20"], "space field 'smc.spring' is not known; allowed: "),
        (["--space", "gain=11,20", "--space", "boundary_layer=1,20"], "leaves out the scenario's value 10.0"),
        (["--space", "gain=1"], "--space 'gain=1' is not allowed; allowed: FIELD=LOW,HIGH"),
        (["--sampler", "cmaes", "--space", "gain=1,20"], "sampler='cmaes' with 1 field is not allowed"),
        (["--sampler", "grid"], "sampler='grid' is not allowed; allowed: 'cmaes', 'tpe'"),
        (["--penalty", "0"], "--penalty=0.0 is not allowed"),
        (["--runs", "0"], "--runs=0 is not allowed"),
    ],
)
def test_bad_search_space_or_objective_is_a_one_line_error(capsys, tmp_path, extra, message):
    argv = ["tune", *ARGS[:4], "--set", SHORT[0], *extra, "--out", str(tmp_path / "x")]
    if "--runs" not in extra:
        argv += ["--runs", "2"]
    assert message in _error(capsys, argv)
    assert not (tmp_path / "x").exists()  # refused before anything is written


def test_a_law_without_a_space_is_refused():
    with pytest.raises(ValueError, match="controller='my_law' has no search space; allowed: smc, afc, pid"):
        search_space("my_law", _scenario().controller("smc"))
    assert search_space("smc", _scenario().controller("smc"), {"gain": Range(1.0, 20.0)}) == {"gain": Range(1.0, 20.0)}


def test_best_toml_is_set_keys_and_a_sweep_controller_table(uninterrupted, tmp_path):
    from payloadctl.tuning.output import write_best

    path = write_best(tmp_path, uninterrupted)
    doc = tomllib.loads(path.read_text())
    best = uninterrupted.best_params
    assert doc["smc"] == best and doc["controller"] == best
    assert (
        doc["tune"]["cost"] == uninterrupted.best_cost
        and doc["tune"]["heldout_cost"] == uninterrupted.heldout_best["cost"]
    )
    # --set keys: every line "smc.<field> = value" works as payloadctl simulate --set smc.<field>=value
    scen = registry.resolve_sets(_scenario(), [f"smc.{k}={x!r}" for k, x in doc["smc"].items()])
    assert all(getattr(scen.controller("smc"), k) == x for k, x in best.items())
    # a sweep's [controller] table: every key a float setting of the controller section
    kinds = section_kinds(_scenario(), "smc")["controller"]
    assert all(coerce(f"controller.{k}", kinds[k], x) == x for k, x in doc["controller"].items())
    assert read_best(path) == ("paper_va", "smc", best, doc["tune"])


def test_trials_as_dask_tasks_then_resume(uninterrupted, tmp_path):
    distributed = pytest.importorskip("distributed")
    with (
        distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=False, dashboard_address=":0") as cluster,
        distributed.Client(cluster, set_as_default=False) as client,
    ):
        report = tune(_config(trials=8), tmp_path, scheduler=client)
        assert len(report.trials) == report.computed == 8
        assert sum(bool(t.user_attrs.get("paper")) for t in report.trials) == 1
        paper = next(t for t in report.trials if t.user_attrs.get("paper"))
        assert paper.value == uninterrupted.paper_cost  # the same scenarios, the same cost, wherever it ran
        assert report.best_cost <= report.paper_cost
        longer = tune(_config(trials=11), tmp_path, resume=True, scheduler=client)
    assert (len(longer.trials), longer.computed) == (11, 3)
    assert [t.params for t in longer.trials[:8]] == [t.params for t in report.trials]
    assert sum(bool(t.user_attrs.get("paper")) for t in longer.trials) == 1


def test_tpe_sampler_and_a_one_field_space(uninterrupted, tmp_path):
    config = _config(trials=5, sampler="tpe", space={"gain": Range(0.01, 20.0, log=True)})
    report = tune(config, tmp_path)
    assert len(report.trials) == 5 and all(set(t.params) == {"gain"} for t in report.trials)
    assert report.trials[0].params == {"gain": 10.0} and report.paper_cost == uninterrupted.paper_cost
    assert len({t.params["gain"] for t in report.trials}) == 5
