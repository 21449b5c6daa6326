import contextlib
import io
import re
import shlex
from pathlib import Path

import pytest

README = Path(__file__).resolve().parents[1] / "README.md"


def _example_code() -> str:
    text = README.read_text()
    section = text.split("## Example", 1)[1]
    match = re.search(r"```python\n(.*?)```", section, re.S)
    assert match, "the README's Example section has no python block"
    return match.group(1)


def test_readme_example_runs_and_prints_both_controllers():
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(_example_code(), "README-example", "exec"), {})
    lines = out.getvalue().strip().splitlines()
    assert [ln.split(":")[0] for ln in lines] == ["SMC", "AFC"]
    assert all("ok=True" in ln for ln in lines)
    shown = re.search(r"```text\n(.*?)```", README.read_text().split("<!-- example-output:start -->")[1], re.S)
    assert shown.group(1).strip().splitlines() == lines  # the README shows what the example prints


def test_readme_names_two_setup_commands():
    text = README.read_text()
    setup = text.split("## Set-up", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)```", setup, re.S)
    assert len(blocks) == 2
    assert "payloadctl reproduce" in blocks[0]
    assert "pytest" in blocks[1]
    ci = (README.parent / ".ci" / "run").read_text()
    assert blocks[1].strip() in ci


def _bash_lines() -> list[str]:
    """Every command line of the README's ``bash`` blocks, comments removed."""
    blocks = re.findall(r"```bash\n(.*?)```", README.read_text(), re.S)
    lines = [ln.split(" #", 1)[0].strip() for b in blocks for ln in b.splitlines()]
    return [ln for ln in lines if ln]


def _payloadctl_commands() -> list[list[str]]:
    """The arguments of every ``payloadctl ...`` command in the README (also inside ``a && payloadctl b``)."""
    out = []
    for line in _bash_lines():
        for part in line.split("&&"):
            words = shlex.split(part.strip())
            if words and words[0] == "payloadctl":
                out.append(words[1:])
    return out


def test_readme_payloadctl_commands_parse():
    from payloadctl.cli import build_parser

    commands = _payloadctl_commands()
    assert {c[0] for c in commands if c} >= {"reproduce", "montecarlo", "sweep", "simulate", "list"}
    for args in commands:
        parsed = build_parser().parse_args(args)  # unknown options or bad values raise UsageError
        assert callable(parsed.func), args


@pytest.mark.parametrize("command", ["list", "simulate", "reproduce", "montecarlo", "sweep"])
def test_readme_commands_have_help(command, capsys):
    from payloadctl.cli import main

    assert [command] in [c[:1] for c in _payloadctl_commands()]
    with pytest.raises(SystemExit) as exc:
        main([command, "--help"])
    assert exc.value.code == 0
    assert f"usage: payloadctl {command}" in capsys.readouterr().out


def test_readme_links_point_to_files_that_exist():
    links = re.findall(r"\]\(([^)#]+)\)", README.read_text())
    local = [ln for ln in links if "://" not in ln]
    assert any(ln.startswith("docs/") for ln in local)
    assert "docs/paper.rst" in local
    missing = [ln for ln in local if not (README.parent / ln).exists()]
    assert missing == []


def test_readme_points_inside_the_repository():
    text = README.read_text()
    assert "shared/" not in text and "PAPER.md" not in text
