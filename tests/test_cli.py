"""``payloadctl list``, ``simulate`` and ``reproduce``, and their bad-input handling (one line, exit 2)."""

import csv
import io
import json
import os
import subprocess
import sys

import pytest

from payloadctl import registry
from payloadctl.cli import main
from payloadctl.experiments import CSV_COLUMNS

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_list_prints_one_line_per_entry(capsys):
    assert main(["list"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    names = [ln.split()[1] for ln in lines]
    from payloadctl.arms import ARM_MODELS
    from payloadctl.arms.scenarios import CASES

    assert names == [*registry.PLANTS, *registry.CONTROLLERS, *registry.SCENARIOS, *CASES, *ARM_MODELS]
    assert [ln.split()[0] for ln in lines] == (
        ["plant"] * len(registry.PLANTS)
        + ["controller"] * len(registry.CONTROLLERS)
        + ["scenario"] * (len(registry.SCENARIOS) + len(CASES))
        + ["arm"] * len(ARM_MODELS)
    )


def test_simulate_prints_and_writes_metrics_and_figure(tmp_path, capsys):
    out = tmp_path / "run"
    argv = ["simulate", "--scenario", "paper_vb", "--controller", "afc", "--set", "duration=5", "--out", str(out)]
    assert main([*argv, "--set", "afc.learning_rate_f=50"]) == 0
    text = capsys.readouterr().out
    assert "paper_vb / afc: completed" in text and "max_abs_error" in text
    record = json.loads((out / "paper_vb_afc.json").read_text())
    assert record["ok"] is True and record["overrides"] == ["duration=5", "afc.learning_rate_f=50"]
    assert set(record["metrics"]) >= {"max_abs_error", "iae", "steady_state_error", "end_error", "control_effort"}
    assert 0 < record["metrics"]["control_effort"] < 100  # 5 s of about 2.2 V: V^2 s
    assert (out / "paper_vb_afc.png").read_bytes()[:8] == PNG_MAGIC
    assert sorted(p.name for p in out.iterdir()) == ["paper_vb_afc.json", "paper_vb_afc.png"]


def test_simulate_a_diverged_run_is_reported_with_exit_1(tmp_path, capsys):
    argv = ["simulate", "--scenario", "paper_va", "--controller", "smc", "--set", "duration=5", "--set",
            "smc.gain=0", "--set", "smc.nominal_drift=1000", "--out", str(tmp_path), "--no-figure"]  # fmt: skip
    assert main(argv) == 1
    assert "diverged" in capsys.readouterr().out
    record = json.loads((tmp_path / "paper_va_smc.json").read_text())
    assert record["ok"] is False and record["metrics"]["iae"] is None  # NaN -> null: valid JSON


def test_reproduce_writes_tables_and_figures(tmp_path, capsys):
    assert main(["reproduce", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "Table I" in text and "Table III" in text and text.count("paper ") >= 4 and "[holds]" in text
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["table1.csv", "table3.csv", "fig3.png", "fig5.png", "fig6.png", "adaptation.png"]
    )
    for name in ("table1.csv", "table3.csv"):
        rows = list(csv.DictReader(io.StringIO((tmp_path / name).read_text())))
        assert list(rows[0]) == list(CSV_COLUMNS)
        assert [(r["controller"], r["source"]) for r in rows] == [
            ("smc", "paper"),
            ("smc", "payloadctl"),
            ("afc", "paper"),
            ("afc", "payloadctl"),
        ]
        assert all((r["end_error"] == "") == (r["source"] == "paper") for r in rows)
    for name in ("fig3.png", "fig5.png", "fig6.png", "adaptation.png"):
        assert (tmp_path / name).read_bytes()[:8] == PNG_MAGIC


@pytest.mark.parametrize(
    "argv, expected",
    [
        (["simulate", "--scenario", "nope", "--controller", "smc"], "scenario='nope' is not known; allowed: paper_va"),
        (["simulate", "--scenario", "paper_va", "--controller", "nope"], "controller='nope' is not known"),
        (["simulate", "--scenario", "paper_va", "--controller", "smc", "--set", "smc.gian=3"], "allowed: duration"),
        (["simulate", "--scenario", "paper_va", "--controller", "smc", "--set", "smc.gain=-1"],
         "smc.gain='-1' is not allowed; allowed: a finite number >= 0"),
        (["simulate", "--scenario", "paper_va", "--controller", "smc", "--set", "duration=0"],
         "duration='0' is not allowed; allowed: a number > 0"),
        (["simulate", "--scenario", "paper_va", "--controller", "smc", "--set", "smc.switching=bang"],
         "allowed: sgn or sat or tanh"),
        (["simulate", "--scenario", "paper_va"], "required: --controller"),
    ],
)  # fmt: skip
def test_bad_input_is_one_line_exit_2_and_writes_nothing(argv, expected, tmp_path, capsys):
    out = tmp_path / "out"
    assert main([*argv, "--out", str(out)]) == 2
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert err.startswith("payloadctl: error: ") and expected in err
    assert "\n" not in err and "Traceback" not in err
    assert not out.exists()


def test_out_that_is_a_file_is_bad_input(tmp_path, capsys):
    target = tmp_path / "file"
    target.write_text("keep")
    assert main(["reproduce", "--out", str(target)]) == 2
    assert "is not allowed; allowed: a folder" in capsys.readouterr().err
    assert target.read_text() == "keep"


def test_bad_input_through_the_real_entry_point():
    proc = subprocess.run(
        [sys.executable, "-m", "payloadctl.cli", "simulate", "--scenario", "nope", "--controller", "smc"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "Traceback" not in proc.stderr
    assert "scenario='nope'" in proc.stderr


def _entry_code(prelude: str, argv: list[str]) -> list[str]:
    """The command line of a child interpreter that runs ``prelude``, then ``entry()`` (the script's own exit)
    with ``argv``."""
    code = f"import sys\n{prelude}\nsys.argv = ['payloadctl', *{argv!r}]\nfrom payloadctl.cli import entry\nentry()\n"
    return [sys.executable, "-c", code]


def _entry(prelude: str, argv: list[str]) -> subprocess.CompletedProcess:
    """:func:`_entry_code` run to its end, its output captured."""
    return subprocess.run(_entry_code(prelude, argv), capture_output=True, text=True)


def test_the_quick_exit_flushes_the_output_runs_the_exit_handlers_and_keeps_the_exit_code():
    handler = "import atexit\natexit.register(lambda: print('handler ran'))"
    proc = _entry(handler, ["list"])
    assert proc.returncode == 0
    lines = proc.stdout.splitlines()
    assert len(lines) > 10 and lines[-1] == "handler ran"  # everything the command printed, then the handler
    bad = _entry(handler, ["simulate", "--scenario", "nope", "--controller", "smc"])
    assert bad.returncode == 2 and "scenario='nope'" in bad.stderr and bad.stdout == "handler ran\n"


def test_the_quick_exit_waits_for_a_thread_that_is_still_running(capsys):
    # a thread that ends only when this test writes to the child's stdin, once it has read the command's whole
    # output: the process must join it (a quick exit would end it before it prints its line)
    assert main(["list"]) == 0
    expected = capsys.readouterr().out.splitlines()
    thread = (
        "import threading\n"
        "threading.Thread(target=lambda: print('thread read ' + sys.stdin.readline().strip())).start()"
    )
    env = {**os.environ, "PYTHONUNBUFFERED": "1"}
    with subprocess.Popen(_entry_code(thread, ["list"]), stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                          env=env) as p:  # fmt: skip
        got = [p.stdout.readline().rstrip("\n") for _ in expected]
        try:
            p.stdin.write("go\n")
            p.stdin.close()
        except BrokenPipeError:  # the process has ended already: the assertions below say so
            pass
        rest = p.stdout.read()
        returncode = p.wait()
    assert got == expected
    assert rest == "thread read go\n" and returncode == 0


def test_a_profiled_command_gets_the_normal_exit_and_its_report(tmp_path):
    report = tmp_path / "list.prof"
    proc = subprocess.run(
        [sys.executable, "-m", "cProfile", "-o", str(report), "-m", "payloadctl", "list"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0 and report.stat().st_size > 0
