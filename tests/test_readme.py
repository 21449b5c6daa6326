import contextlib
import io
import re
from pathlib import Path

README = Path(__file__).resolve().parents[1] / "README.md"


def _example_code() -> str:
    text = README.read_text()
    section = text.split("## Example", 1)[1]
    return re.search(r"```python\n(.*?)```", section, re.S).group(1)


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


def test_readme_interoperability_examples_print_what_the_readme_shows():
    import pytest

    pytest.importorskip("control")
    pytest.importorskip("gymnasium")
    section = README.read_text().split("## Interoperability", 1)[1].split("\n## ", 1)[0]
    codes = re.findall(r"```python\n(.*?)```", section, re.S)
    shown = re.findall(r"```text\n(.*?)```", section, re.S)
    assert len(codes) == len(shown) == 2
    for code, text in zip(codes, shown, strict=True):
        out = io.StringIO()
        with contextlib.redirect_stdout(out):
            exec(compile(code, "README-interop", "exec"), {})
        assert out.getvalue().strip().splitlines() == text.strip().splitlines()
