"""The paper's figures, checked structurally on Agg (axes, labels with units, line styles), and written atomically."""

import subprocess
import sys

import pytest
from matplotlib.figure import Figure

from payloadctl.plotting import paper as pp

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def rep(reproduced):
    return reproduced  # one reproduce() per test process (conftest.py), shared with the other modules


def _labelled(ax) -> dict[str, str]:
    """Line label -> line style of an axes."""
    return {line.get_label(): line.get_linestyle() for line in ax.get_lines()}


def _assert_controllers(ax):
    styles = _labelled(ax)
    assert styles["SMC"] == "--" and styles["AFC"] == ":"


def test_fig3_structure(rep):
    fig = pp.fig3(rep)
    axes = fig.get_axes()
    assert len(axes) == 4
    assert [ax.get_ylabel() for ax in axes] == ["angle x1 (rad)", "error e (rad)", "input u (m)", "payload m (kg)"]
    assert axes[-1].get_xlabel() == "time t (s)"
    for ax in axes[:3]:
        _assert_controllers(ax)
    assert "set-point" in _labelled(axes[0]) and "payload" in _labelled(axes[3])
    # the payload line shows the scenario's ten payloads
    payload = axes[3].get_lines()[0].get_ydata()
    assert sorted(set(payload)) == sorted(set(rep.va.payload.values))
    assert axes[0].get_legend() is not None


def test_fig5_and_fig6_structure(rep):
    axes5 = pp.fig5(rep).get_axes()
    assert [ax.get_ylabel() for ax in axes5] == ["angle x1 (rad)", "error e (rad)"]
    axes6 = pp.fig6(rep).get_axes()
    assert [ax.get_ylabel() for ax in axes6] == ["velocity x2 (rad/s)", "input u (V)"]
    for ax in axes5 + axes6:
        _assert_controllers(ax)
        assert ax.get_xlim()[1] >= 100.0


def test_adaptation_structure(rep):
    axes = pp.adaptation(rep).get_axes()
    assert len(axes) == 3
    assert axes[0].get_ylabel() == "V-A g (rad/s^2/m)" and axes[1].get_ylabel() == "V-B g (rad/s^2/V)"
    for ax in axes[:2]:
        assert set(_labelled(ax)) == {"true g(x)", "AFC g_hat(x)"}
    assert axes[2].get_yscale() == "log" and "(s)" in axes[2].get_ylabel()
    assert set(_labelled(axes[2])) == {"V-A lambda_min", "V-B lambda_min"}


def test_run_figure_structure(rep):
    fig = pp.run_figure(rep.vb, "afc", rep.vb_results["afc"])
    axes = fig.get_axes()
    assert len(axes) == 4 and axes[2].get_ylabel() == "input u (V)"
    assert {"set-point", "reference y_r", "AFC"} <= set(_labelled(axes[0]))


def test_figures_are_written_as_png_without_leftovers(rep, tmp_path):
    figs = pp.paper_figures(rep)
    assert set(figs) == {"fig3.png", "fig5.png", "fig6.png", "adaptation.png"}
    fig = figs["fig5.png"]
    assert isinstance(fig, Figure)
    pp.save(fig, tmp_path / "fig5.png")
    assert (tmp_path / "fig5.png").read_bytes()[:8] == PNG_MAGIC
    assert [p.name for p in tmp_path.iterdir()] == ["fig5.png"]


def test_failed_save_leaves_nothing(rep, tmp_path):
    fig = pp.fig6(rep)

    def broken(path, **kwargs):
        path.write_bytes(PNG_MAGIC)  # half a file, then the failure
        raise RuntimeError("disk full")

    fig.savefig = broken
    with pytest.raises(RuntimeError):
        pp.save(fig, tmp_path / "fig6.png")
    assert list(tmp_path.iterdir()) == []


def test_core_never_imports_plotting_or_cli():
    code = (
        "import sys, payloadctl, payloadctl.experiments, payloadctl.registry, payloadctl.scenarios\n"
        "bad = [m for m in sys.modules if m.startswith(('payloadctl.plotting', 'payloadctl.cli', 'matplotlib'))]\n"
        "assert not bad, bad\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_readme_reproduction_section_shows_the_committed_fig3():
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    text = (root / "README.md").read_text()
    section = text.split("<!-- reproduction:start -->", 1)[1].split("<!-- reproduction:end -->", 1)[0]
    assert "![Figure 3](docs/fig3.png)" in section and "payloadctl reproduce" in section
    assert (root / "docs" / "fig3.png").read_bytes()[:8] == PNG_MAGIC
