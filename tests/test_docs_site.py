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
    assert len(counts) == 10 and all(n >= 1 for n in counts.values()), counts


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
    r"|\bsessions?\b"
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
