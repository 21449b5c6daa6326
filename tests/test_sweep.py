"""Sweeps: deterministic points, a chunked store that survives kills, and Dask execution equal to local."""

import math
import os
import signal
import subprocess
import sys

import numpy as np
import pytest

from payloadctl.cli import main
from payloadctl.sweep import SweepStore, load_sweep_text, run_point, run_sweep

CONFIG = """
[sweep]
name = "test"
controller = "smc"
runs = {runs}
seed = 5
chunk_size = {chunk}

[scenario]
duration = {duration}

[axes.controller.gain]
values = [0.02, 2.0, 10.0]

[axes.controller.boundary_layer]
low = 1.0
high = 30.0
num = {num}
scale = "log"
"""


def _text(runs=3, chunk=2, duration=10.0, num=2):
    return CONFIG.format(runs=runs, chunk=chunk, duration=duration, num=num)


def _same_rows(a: list[dict], b: list[dict]) -> bool:
    def norm(rows):
        return [{k: ("nan" if isinstance(x, float) and math.isnan(x) else x) for k, x in r.items()} for r in rows]

    return norm(a) == norm(b)


def _rows(folder) -> list[dict]:
    with SweepStore(folder) as store:
        return store.rows()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """An uninterrupted local run of the small sweep."""
    out = tmp_path_factory.mktemp("reference")
    sweep = load_sweep_text(_text())
    report = run_sweep(sweep, out)
    assert report.complete and report.computed == sweep.chunks == 3
    return sweep, _rows(out)


# ------------------------------------------------------------------------------------------------ local sweeps
def test_store_holds_every_point_once_with_configuration_and_version(reference, tmp_path):
    sweep, rows = reference
    assert [r["point"] for r in rows] == list(range(6))
    assert [r["chunk"] for r in rows] == [0, 0, 1, 1, 2, 2]
    assert len({r["seed"] for r in rows}) == 6  # per-point seeds (no common random numbers)
    assert rows[0]["controller.gain"] == 0.02 and rows[1]["controller.boundary_layer"] == 30.0
    assert {"iae_median", "max_abs_error_median", "divergence_rate"} <= set(rows[0])
    assert rows[0]["divergence_rate"] == 1.0 and math.isnan(rows[0]["iae_median"])  # k = 0.02 m: the arm falls
    assert rows[-1]["divergence_rate"] == 0.0 and 0 < rows[-1]["iae_median"] < 0.1
    run_sweep(sweep, tmp_path)
    with SweepStore(tmp_path) as store:
        meta = store.meta()
        assert meta["fingerprint"] == sweep.fingerprint() and meta["version"] == __import__("payloadctl").__version__
        assert store.commit_chunk(0, []) is False  # a stored chunk is never written twice
        assert len(store) == 6
    assert (tmp_path / "sweep.json").exists()


def test_point_results_depend_on_the_point_only(reference):
    sweep, rows = reference
    other = load_sweep_text(_text(chunk=4))  # other chunking, other process order
    for i in (0, 3, 5):
        row = run_point(other, i, threads=1)
        assert _same_rows([{**row, "chunk": rows[i]["chunk"]}], [rows[i]])


def test_resume_refuses_another_configuration(reference, tmp_path):
    sweep, _ = reference
    run_sweep(sweep, tmp_path)
    with pytest.raises(ValueError, match="already holds a sweep; allowed: --resume"):
        run_sweep(sweep, tmp_path)
    with pytest.raises(ValueError, match=r"configuration differs in sweep\.runs; allowed"):
        run_sweep(load_sweep_text(_text(runs=4)), tmp_path, resume=True)
    report = run_sweep(sweep, tmp_path, resume=True)
    assert (report.computed, report.skipped) == (0, 3)
    (tmp_path / "junk").mkdir()
    (tmp_path / "junk" / "sweep.sqlite").write_text("not a database")
    with pytest.raises(ValueError, match="is not a payloadctl sweep store"):
        run_sweep(sweep, tmp_path / "junk", resume=True)


def test_partial_store_resumes_to_the_same_rows(reference, tmp_path):
    sweep, rows = reference
    seen = []

    def stop_after_one(result):
        seen.append(result["chunk"])
        raise KeyboardInterrupt  # an interruption right after a commit

    with pytest.raises(KeyboardInterrupt):
        run_sweep(sweep, tmp_path, on_chunk=stop_after_one)
    assert len(_rows(tmp_path)) == 2
    report = run_sweep(sweep, tmp_path, resume=True)
    assert (report.computed, report.skipped) == (2, 1)
    assert _same_rows(_rows(tmp_path), rows)


def test_local_path_never_imports_dask(tmp_path):
    cfg = tmp_path / "s.toml"
    cfg.write_text(_text())
    code = (
        "import sys; from payloadctl.cli import main; "
        f"rc = main(['sweep', {str(cfg)!r}, '--out', {str(tmp_path / 'out')!r}, '--quiet']); "
        "bad = [m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed')]; "
        "assert rc == 0 and not bad, (rc, bad)"
    )
    subprocess.run([sys.executable, "-c", code], check=True, capture_output=True)
    assert (tmp_path / "out" / "heatmap.png").exists()


def test_sigkill_then_resume_equals_an_uninterrupted_run(tmp_path):
    """The sweep process is SIGKILLed by an event, the moment its store holds k = 3 finished chunks (from its own
    on_chunk hook, so no clock or polling decides when), then resumed by the CLI."""
    text = _text(runs=4, chunk=1, duration=20.0, num=8)  # 24 chunks
    cfg = tmp_path / "s.toml"
    cfg.write_text(text)
    out = tmp_path / "out"
    code = (
        "import os, signal, sys\n"
        "from payloadctl.sweep import load_sweep_text, run_sweep\n"
        "done = []\n"
        "def kill_after_three(result):\n"
        "    done.append(result['chunk'])\n"
        "    if len(done) == 3:\n"
        "        os.kill(os.getpid(), signal.SIGKILL)\n"
        f"sweep = load_sweep_text(open({str(cfg)!r}).read(), default_name='s')\n"
        f"run_sweep(sweep, {str(out)!r}, threads=1, on_chunk=kill_after_three)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True)
    assert proc.returncode == -signal.SIGKILL, proc.stderr.decode()
    partial = _rows(out)
    assert len(partial) == 3  # killed mid-sweep: exactly the chunks committed before the kill
    assert main(["sweep", str(cfg), "--out", str(out), "--resume", "--quiet", "--no-plot"]) == 0
    sweep = load_sweep_text(text, default_name="s")
    uninterrupted = tmp_path / "uninterrupted"
    run_sweep(sweep, uninterrupted)
    assert _same_rows(_rows(out), _rows(uninterrupted))
    assert [r["point"] for r in _rows(out)] == list(range(24))


def test_heatmap_structure(reference):
    from payloadctl.plotting.sweep import sweep_heatmap

    sweep, rows = reference
    table = {k: np.array([r[k] for r in rows]) for k in rows[0]}
    fig = sweep_heatmap(table, sweep)
    panels = [ax for ax in fig.axes if ax.get_title()]
    assert [ax.get_title() for ax in panels] == ["median IAE (rad)", "divergence rate"]
    assert len(fig.axes) == 4  # two panels, two colour bars
    assert [t.get_text() for t in panels[0].get_xticklabels()] == ["1", "30"]
    with pytest.raises(ValueError, match="two-axis grid"):
        sweep_heatmap(table, load_sweep_text(_text().split("[axes.controller.boundary_layer]")[0]))


# ------------------------------------------------------------------------------------------------ Dask


@pytest.fixture(scope="module")
def cluster():
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address=":0"
    ) as c:
        yield c


def test_dask_sweep_equals_local(reference, cluster, tmp_path):
    sweep, rows = reference
    report = run_sweep(sweep, tmp_path, scheduler=cluster.scheduler_address)
    assert report.complete and not report.failed
    assert _same_rows(_rows(tmp_path), rows)


def test_dask_worker_killed_mid_sweep_every_row_once(cluster, tmp_path):
    from distributed import Client

    text = _text(runs=8, chunk=2, duration=20.0, num=6)  # 9 chunks of about 0.2 s
    sweep = load_sweep_text(text)
    killed = []
    with Client(cluster, set_as_default=False) as client:
        pids = client.run(os.getpid)

        def kill_a_worker(result):
            # on the first stored chunk (an event, not a moment on the clock) kill one worker: a busy one if the
            # scheduler shows one, else the first; either way the sweep must lose and repeat nothing
            if killed:
                return
            busy = [w for w, keys in client.processing().items() if keys] or sorted(pids)
            os.kill(pids[busy[0]], signal.SIGKILL)
            killed.append(busy[0])

        report = run_sweep(sweep, tmp_path, scheduler=client, on_chunk=kill_a_worker)
    assert len(killed) == 1
    assert report.complete and not report.failed
    rows = _rows(tmp_path)
    assert [r["point"] for r in rows] == list(range(sweep.points))
    local = tmp_path / "local"
    run_sweep(sweep, local)
    assert _same_rows(rows, _rows(local))


def test_cli_on_a_scheduler_address_equals_local(reference, cluster, tmp_path):
    sweep, rows = reference
    cfg = tmp_path / "s.toml"
    cfg.write_text(_text())
    out = tmp_path / "out"
    assert main(["sweep", str(cfg), "--out", str(out), "--scheduler", cluster.scheduler_address, "--quiet"]) == 0
    assert _same_rows(_rows(out), rows)
    assert (out / "heatmap.png").exists() and (out / "sweep.toml").read_text() == cfg.read_text()


def test_workers_with_another_version_are_refused():
    from payloadctl.sweep._execute import _check_workers

    class FakeClient:
        def __init__(self, answer):
            self.answer = answer

        def run(self, fn):
            if isinstance(self.answer, Exception):
                raise self.answer
            return self.answer

    with pytest.raises(ValueError, match="Dask worker tcp://w:1 runs payloadctl 0.0.1, this is"):
        _check_workers(FakeClient({"tcp://w:1": "0.0.1"}))
    with pytest.raises(ValueError, match="cannot run payloadctl .ModuleNotFoundError: No module named 'payloadctl'"):
        _check_workers(FakeClient(ModuleNotFoundError("No module named 'payloadctl'")))
