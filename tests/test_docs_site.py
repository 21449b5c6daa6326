"""The documentation site as a newcomer reads it: each gallery figure once, no notes on how the work was organised,
a quickstart first.

The tests on the built pages (``docs/_build/html``) run only where the site has been built (``.ci/run`` builds it
after the test suite; locally: ``sphinx-build -W --keep-going -b html docs docs/_build/html``); the others check
the scraper, the sources and the docstrings, fast.
"""

from __future__ import annotations

import ast
import contextlib
import html
import importlib
import inspect
import io
import re
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
HTML = DOCS / "_build" / "html"
EXAMPLES = ROOT / "examples"
sys.path.insert(0, str(DOCS / "_ext"))

built = pytest.mark.skipif(not (HTML / "index.html").exists(), reason="the site is not built (docs/_build/html)")


# ------------------------------------------------------------------------------- the gallery's figures
class _Block:
    """What sphinx-gallery hands a scraper for one code block: the example's namespace and image paths."""

    def __init__(self, tmp_path: Path, namespace: dict):
        self.paths = iter(tmp_path / f"sphx_glr_example_{i:03d}.png" for i in range(1, 100))
        self.vars = {"example_globals": namespace, "image_path_iterator": self.paths}
        self.conf = {"src_dir": str(tmp_path)}


def _saved(rst: str) -> list[str]:
    """The images of a scraper's reST, one per ``image-sg`` directive."""
    return re.findall(r"\.\. image-sg:: /(sphx_glr_example_\d{3}\.png)", rst)


def test_scraper_saves_the_figures_payloadctl_made_and_leaves_pyplot_figures(tmp_path):
    pytest.importorskip("sphinx_gallery")
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.figure import Figure
    from payloadctl_sphinx import figure_scraper

    plt.close("all")
    try:
        ns: dict = {}
        # block 1: a pyplot figure (the matplotlib scraper's) and a Figure made as payloadctl.plotting makes them
        ns["fig"], _ = plt.subplots()
        ns["made"] = Figure()
        ns["made"].subplots().plot([0, 1])
        block = _Block(tmp_path, ns)
        assert _saved(figure_scraper(None, block.vars, block.conf)) == ["sphx_glr_example_001.png"]
        assert (tmp_path / "sphx_glr_example_001.png").exists()
        plt.close("all")  # what the matplotlib scraper does after saving: the pyplot figure loses its manager
        assert ns["fig"].canvas.manager is None
        # block 2: both still in the namespace, one new payloadctl figure: only that one is saved
        ns["later"] = Figure()
        block.vars["example_globals"] = ns
        assert _saved(figure_scraper(None, block.vars, block.conf)) == ["sphx_glr_example_002.png"]
        # block 3: nothing new, nothing saved
        assert _saved(figure_scraper(None, block.vars, block.conf)) == []
    finally:
        plt.close("all")


def test_scraper_leaves_a_pyplot_figure_closed_before_it_runs(tmp_path):
    """A pyplot figure it never saw open (the matplotlib scraper ran first) is still not saved: pyplot numbered it."""
    pytest.importorskip("sphinx_gallery")
    import matplotlib.pyplot as plt
    from payloadctl_sphinx import figure_scraper

    fig, _ = plt.subplots()
    plt.close(fig)
    block = _Block(tmp_path, {"fig": fig})
    assert _saved(figure_scraper(None, block.vars, block.conf)) == []


def test_conf_runs_the_payloadctl_scraper_before_matplotlibs():
    conf = (DOCS / "conf.py").read_text()
    scrapers = re.search(r'"image_scrapers":\s*\(([^)]*)\)', conf).group(1)
    assert [s.strip().strip("\"'") for s in scrapers.split(",") if s.strip()] == ["payloadctl_sphinx", "matplotlib"]


def _figures_made(script: Path) -> int:
    """How many figures an example makes: its calls of ``plt.subplots``/``plt.figure``/``plt.subplot_mosaic`` and of
    the functions it imports from ``payloadctl.plotting`` (each returns one Figure), none of them in a loop."""
    tree = ast.parse(script.read_text())
    plotting = {
        alias.asname or alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("payloadctl.plotting")
        for alias in node.names
    }
    loops = (ast.For, ast.While, ast.ListComp, ast.DictComp, ast.SetComp, ast.GeneratorExp, ast.FunctionDef)
    count = 0

    def visit(node, in_loop):
        nonlocal count
        if isinstance(node, ast.Call):
            f = node.func
            pyplot = isinstance(f, ast.Attribute) and isinstance(f.value, ast.Name) and f.value.id == "plt"
            if (pyplot and f.attr in {"subplots", "figure", "subplot_mosaic"}) or (
                isinstance(f, ast.Name) and f.id in plotting
            ):
                assert not in_loop, f"{script.name}:{node.lineno}: a figure made in a loop cannot be counted here"
                count += 1
        for child in ast.iter_child_nodes(node):
            visit(child, in_loop or isinstance(node, loops))

    visit(tree, False)
    return count


def test_every_example_makes_a_figure():
    counts = {p.stem: _figures_made(p) for p in sorted(EXAMPLES.glob("plot_*.py"))}
    assert len(counts) >= 10 and all(n >= 1 for n in counts.values()), counts


@built
def test_each_built_example_page_shows_each_figure_once():
    pages = {}
    for script in sorted(EXAMPLES.glob("plot_*.py")):
        page = (HTML / "auto_examples" / f"{script.stem}.html").read_text()
        images = re.findall(rf'<img[^>]*src="[^"]*_images/sphx_glr_{re.escape(script.stem)}_\d{{3}}\.png"', page)
        pages[script.stem] = (len(images), _figures_made(script))
    assert {k: shown for k, (shown, _) in pages.items()} == {k: made for k, (_, made) in pages.items()}


# ---------------------------------------------------------------------- how the work was organised
# A work session ("sixth session", "in this session"), an issue by number, the developers who shared a machine, an
# issue's target: they speak of how the work was organised, not of the project. A session of a library (an HTTP,
# Dask, SQL or interactive session) is a word of the project and is allowed.
INTERNAL = re.compile(
    r"\bissue\s+#?\d+"
    r"|\bissue\s*#"
    r"|\bsessions?\b"
    r"|\bother\s+developers\b"
    r"|\btargets?\s+(?:of\s+issue|\d[\d.e+]*\b)"
    r"|\bthe\s+brief\b"
    r"|developers['’]\s+jobs"
    r"|\b(?:shared|used)\s+(?:with|by)\s+(?:\w+\s+){0,2}developers\b"
    r"|\btarget\s+[\w.]+:\s+not\s+met\b",
    re.IGNORECASE,
)
_LIBRARY_SESSION = re.compile(
    r"(?:https?|dask|client|requests|aiohttp|sql|sqlalchemy|sqlite|database|orm|interactive|python|ipython|"
    r"jupyter|repl|tmux|ssh|login|tls|browser|optuna)\W{0,3}$",
    re.IGNORECASE,
)


def internal_phrases(text: str) -> list[str]:
    """The phrases of ``text`` that speak of how the work was organised (with a little context)."""
    text = re.sub(r"\s+", " ", text)
    found = []
    for m in INTERNAL.finditer(text):
        before = text[max(0, m.start() - 24) : m.start()]
        if m.group(0).lower().startswith("session") and _LIBRARY_SESSION.search(before):
            continue
        found.append(text[max(0, m.start() - 40) : m.end() + 20].strip())
    return found


def test_internal_phrases_are_recognised():
    for phrase in (
        'BENCHMARKS.md, "Issue 14, sixth session"',
        "2 cores shared with four other developers' jobs",
        "a 2-core machine shared with other developers' jobs",
        "a 2-core Intel Xeon shared by five developers (load average 7 to 9)",
        "13.8 before the rework, same session; target 20: not met",
        "measured in this session",
        "see issue #4",
        "Issue 1",
        "as issue #12 asks",
        "machine shared with other developers",
        "18.9 wall (target 20: not met)",
        "## Targets of issue 4",
        "the command of the brief",
    ):
        assert internal_phrases(phrase), phrase
    for phrase in (
        "on a 2-core Intel Xeon, load average 1-2",
        "a Dask session, an HTTP session or a Python session",
        "copyright 2026, payloadctl developers",
        "the tool's target pose is met when the error is below 1 mm",
    ):
        assert internal_phrases(phrase) == [], phrase


def _doc_sources() -> list[Path]:
    pages = [*DOCS.rglob("*.rst"), *DOCS.rglob("*.py"), *EXAMPLES.glob("*")]
    skip = {"_build", "auto_examples", "generated"}
    return sorted(p for p in pages if p.is_file() and not skip & set(p.relative_to(ROOT).parts))


def test_doc_sources_speak_of_the_project_only():
    offending = {
        str(p.relative_to(ROOT)): hits
        for p in _doc_sources()
        if p.name != "test_docs_site.py" and (hits := internal_phrases(p.read_text()))
    }
    assert offending == {}


def _documented_modules() -> list[str]:
    names = {"payloadctl"}
    for page in (DOCS / "api").glob("*.rst"):
        names |= set(re.findall(r"^\.\. (?:auto|current)module:: (payloadctl[\w.]*)", page.read_text(), re.M))
    return sorted(names)


def _public_docstrings():
    """``(name, docstring)`` of what the API reference renders: the documented modules, their public members
    (classes with their public members), and the attribute docstrings of their public module-level names."""
    seen: set[int] = set()
    for modname in _documented_modules():
        module = importlib.import_module(modname)
        yield modname, module.__doc__ or ""
        source = inspect.getsourcefile(module)
        tree = ast.parse(Path(source).read_text())
        for a, b in zip(tree.body, tree.body[1:], strict=False):  # NAME = ... followed by a string
            targets = a.targets if isinstance(a, ast.Assign) else [a.target] if isinstance(a, ast.AnnAssign) else []
            doc = b.value.value if isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant) else None
            for t in targets:
                if isinstance(t, ast.Name) and not t.id.startswith("_") and isinstance(doc, str):
                    yield f"{modname}.{t.id}", doc
        for name, obj in vars(module).items():
            if name.startswith("_") or id(obj) in seen or not (inspect.isclass(obj) or callable(obj)):
                continue
            if not getattr(obj, "__module__", "").startswith("payloadctl"):
                continue
            seen.add(id(obj))
            yield f"{modname}.{name}", inspect.getdoc(obj) or ""
            if inspect.isclass(obj):
                for member, value in vars(obj).items():
                    if not member.startswith("_") or member == "__init__":
                        yield f"{modname}.{name}.{member}", inspect.getdoc(value) or ""


def test_public_docstrings_speak_of_the_project_only():
    offending = {name: hits for name, doc in _public_docstrings() if (hits := internal_phrases(doc))}
    assert offending == {}


@built
def test_built_pages_speak_of_the_project_only():
    offending = {}
    for page in sorted(HTML.rglob("*.html")):
        if "_sources" in page.parts or "_static" in page.parts:
            continue
        text = re.sub(r"<script.*?</script>|<style.*?</style>", " ", page.read_text(), flags=re.S)
        text = html.unescape(re.sub(r"<[^>]+>", " ", text))
        if hits := internal_phrases(text):
            offending[str(page.relative_to(HTML))] = hits
    assert offending == {}


# ------------------------------------------------------------------------------------------ the quickstart
def _root_toctree() -> list[str]:
    index = (DOCS / "index.rst").read_text()
    toctree = index.split(".. toctree::", 1)[1]
    return [ln.strip() for ln in toctree.splitlines()[1:] if ln.strip() and not ln.strip().startswith(":")]


def test_quickstart_comes_first_in_the_navigation():
    entries = _root_toctree()
    assert entries[0] == "quickstart" and entries.index("quickstart") < entries.index("guide/index"), entries
    assert (DOCS / "quickstart.rst").exists()


def _quickstart_blocks() -> list[tuple[str, str]]:
    """``(language, code)`` of the quickstart's code blocks, dedented."""
    blocks = re.findall(r"^\.\. code-block:: (\S+)\n((?:\n|   .*\n)+)", (DOCS / "quickstart.rst").read_text(), re.M)
    return [(lang, "\n".join(ln[3:] for ln in body.strip("\n").splitlines()) + "\n") for lang, body in blocks]


def test_quickstart_example_prints_what_the_page_shows():
    blocks = _quickstart_blocks()
    (i,) = [k for k, (lang, _) in enumerate(blocks) if lang == "python"]
    lang, shown = blocks[i + 1]
    assert lang == "text"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(blocks[i][1], "quickstart", "exec"), {})
    assert out.getvalue().strip().splitlines() == shown.strip().splitlines()


def test_quickstart_links_what_comes_next():
    text = (DOCS / "quickstart.rst").read_text()
    for target in ("guide/index", "auto_examples/index", "api/index", "sphx_glr_auto_examples_plot_2_single_run.py"):
        assert target in text, target
    assert "payloadctl reproduce --out" in text
    assert 'pip install ".[all]"' in text


@built
def test_quickstart_page_is_built_first_in_the_navigation():
    page = (HTML / "index.html").read_text()
    nav = re.findall(r'href="(quickstart|guide/index|auto_examples/index|paper|api/index)\.html"', page)
    assert nav and nav[0] == "quickstart", nav


# ---------------------------------------------------------------------------- the command-line reference
def _cli_reference():
    from payloadctl_cli import options, subcommands

    from payloadctl.cli import build_parser

    parser = build_parser()
    return [(name, [a.option_strings or [a.metavar or a.dest] for a in options(sub)]) for name, _, sub in
            subcommands(parser)]  # fmt: skip


def test_cli_reference_source_has_every_command_and_option():
    pytest.importorskip("sphinx")
    from payloadctl_cli import reference_rst

    from payloadctl.cli import COMMANDS, build_parser

    rst = "\n".join(reference_rst(build_parser()))
    commands = _cli_reference()
    assert [name for name, _ in commands] == list(COMMANDS)
    for name, opts in commands:
        section = rst.split(f".. _cli-{name}:", 1)[1].split(".. _cli-", 1)[0]
        for strings in opts:
            for s in strings:
                assert re.search(rf"^\.\. option:: (?:.*, )?{re.escape(s)}\b", section, re.M), (name, s)
    assert "payloadctl tune" in rst and "--no-progress" in rst.split(".. _cli-tune:")[1]


@built
def test_built_cli_reference_shows_every_command_and_option():
    page = (HTML / "api" / "cli.html").read_text()
    for name, opts in _cli_reference():
        assert f'id="cli-{name}"' in page, name
        section = page.split(f'id="cli-{name}"', 1)[1].split('id="cli-', 1)[0]
        names = {
            html.unescape(n)
            for n in re.findall(r'<span class="sig-name descname"><span class="pre">([^<]+)</span>', section)
        }
        for strings in opts:
            for s in strings:
                assert s in names, (name, s, sorted(names))


# ------------------------------------------------------------------------------------- offline maths
def test_mathjax_is_bundled_not_fetched():
    conf = (DOCS / "conf.py").read_text()
    path = re.search(r'^mathjax_path = "([^"]+)"', conf, re.M).group(1)
    assert not path.startswith(("http:", "https:", "//"))
    bundled = DOCS / "_static" / path
    assert bundled.exists() and bundled.stat().st_size < 2_500_000
    assert "MathJax" in bundled.read_text(errors="replace")
    assert (bundled.parent / "LICENSE").exists()


@built
def test_built_pages_load_mathjax_from_the_site():
    page = (HTML / "guide" / "laws.html").read_text()
    scripts = re.findall(r'<script[^>]*src="([^"]*mathjax[^"]*)"', page, re.I)
    assert scripts and all(s.split("?")[0].endswith("_static/mathjax/tex-svg-full.js") for s in scripts), scripts
    assert '<span class="math notranslate nohighlight">' in page or 'class="math' in page
    for p in HTML.rglob("*.html"):
        if "_static" not in p.parts:
            assert not re.search(r"src=\"https?://[^\"]*mathjax", p.read_text(), re.I), p


# ------------------------------------------------------------------------- figures, tables and folded logs
@built
def test_guides_show_figures_and_their_examples():
    for page in ("laws", "arms", "tuning", "realtime"):
        text = (HTML / "guide" / f"{page}.html").read_text()
        assert "sphx-glr-thumbcontainer" in text, page  # a minigallery with at least one example
    for page in ("arms", "realtime", "tuning"):  # the arm drawn, the loop's period histogram, the league tables
        text = (HTML / "guide" / f"{page}.html").read_text()
        assert re.search(r"<img[^>]+src=\"[^\"]+\.png\"", text), page


@built
def test_api_pages_list_the_examples_that_use_them():
    text = (HTML / "api" / "generated" / "payloadctl.simulate.html").read_text()
    assert "Examples using" in text and "sphx-glr-thumbcontainer" in text


@built
def test_tuning_guide_renders_tables_and_folds_its_logs():
    text = (HTML / "guide" / "tuning.html").read_text()
    assert len(re.findall(r'<table class="[^"]*payloadctl-wide', text)) == 4  # gains and league, V-A and V-B
    assert text.count("<details") == 4
    outside = re.sub(r"<details.*?</details>", "", text, flags=re.S)
    assert "| rank | law |" not in outside  # no pipe table left in a code block


def test_tuning_guide_code_lines_fit_the_column():
    text = (DOCS / "guide" / "tuning.rst").read_text()
    text = re.sub(r"<details.*?</details>", "", text, flags=re.S)
    long = []
    for block in re.findall(r"^\.\. code-block:: \w+\n((?:   :.*\n)*)((?:\n|   .*\n)+)", text, re.M):
        if "payloadctl-wrap" in block[0]:
            continue  # a block whose long lines wrap (CSS)
        long += [ln for ln in block[1].splitlines() if len(ln) - 3 > 100]
    assert long == []


def test_league_tables_are_csv_files_the_guide_reads():
    import csv

    text = (DOCS / "guide" / "tuning.rst").read_text()
    files = re.findall(r":file: (league/\S+\.csv)", text)
    assert len(files) == 4
    for f in files:
        with (DOCS / "guide" / f).open(newline="") as fh:
            rows = list(csv.reader(fh))
        assert len(rows) == 10 and len({len(r) for r in rows}) == 1, f  # a header and nine laws


# ---------------------------------------------------------------------------------------- performance
def test_benchmarks_hold_current_figures_each_with_its_command_and_machine():
    text = (ROOT / "BENCHMARKS.md").read_text()
    assert internal_phrases(text) == []
    sections = re.split(r"^## ", text, flags=re.M)[1:]
    for section in sections:
        title = section.splitlines()[0]
        if title == "Where the time goes":
            continue  # an explanation; its measurements are in its subsection
        assert "Command" in section or "`python" in section, title
        assert re.search(r"Intel Xeon|AMD EPYC|Intel\(R\) Xeon|2-core machines", section), title
        assert re.search(r"20\d\d", section), title  # a date
    for cited in (
        "Cold start",
        "The script's quick exit",
        "Arm commands compile ahead in parallel processes",
        "User plants cached on disk",
        "The suite's scheduling",
        "Where the suite's time goes",
        "Lanes regrouped inside a kernel call",
        "Real-time loop",
        "Serial arms",
        "Where the time goes",
    ):
        assert re.search(rf"^#+ {re.escape(cited)}", text, re.M), cited  # sections the README and docs name


@built
def test_performance_page_is_benchmarks_md():
    page = html.unescape(re.sub(r"<[^>]+>", " ", (HTML / "performance.html").read_text()))
    page = re.sub(r"\s+", " ", page)
    for figure in ("6.63 ms", "1573x", "14.82 s", "46 times faster", "196.0 s"):
        assert figure in page, figure
