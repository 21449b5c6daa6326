"""The documentation's sources: the guide's code runs as shown, the site's structure, release files.

Building the site itself (Sphinx, the gallery) is CI's job (``.ci/run``); these tests check what can be checked
without Sphinx, fast.
"""

from __future__ import annotations

import contextlib
import io
import re
import sys
import tomllib
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
sys.path.insert(0, str(DOCS / "_ext"))

from payloadctl_sphinx import escape_bars, keep_sentence  # noqa: E402


def _blocks(page: Path) -> list[tuple[str, str]]:
    """``(language, code)`` of every ``.. code-block::`` of an reST page, dedented."""
    out = []
    lines = page.read_text().splitlines()
    i = 0
    while i < len(lines):
        m = re.match(r"(\s*)\.\. code-block:: (\S+)", lines[i])
        if not m:
            i += 1
            continue
        indent, lang = len(m.group(1)), m.group(2)
        i += 1
        body = []
        while i < len(lines) and (not lines[i].strip() or len(lines[i]) - len(lines[i].lstrip()) > indent):
            body.append(lines[i])
            i += 1
        text = "\n".join(body).strip("\n")
        width = min((len(ln) - len(ln.lstrip()) for ln in text.splitlines() if ln.strip()), default=0)
        out.append((lang, "\n".join(ln[width:] for ln in text.splitlines()) + "\n"))
    return out


def _run(code: str, namespace: dict, name: str) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        exec(compile(code, name, "exec"), namespace)
    return out.getvalue()


# ------------------------------------------------------------------------------------------- structure
def _toctree_entries(page: Path) -> list[str]:
    """The documents the toctrees of ``page`` list, as paths relative to ``docs/`` without suffix."""
    out = []
    for block in page.read_text().split(".. toctree::")[1:]:
        for line in block.splitlines()[1:]:
            if line.strip() and not line.startswith("   "):
                break
            entry = line.strip()
            if not entry or entry.startswith(":"):
                continue
            entry = re.sub(r"^.*<(.+)>$", r"\1", entry)  # "Title <doc>"
            if entry.startswith("/"):
                out.append(entry[1:])
            else:
                out.append(str((page.parent / entry).resolve().relative_to(DOCS.resolve())))
    return out


def _pages() -> set[str]:
    skip = {"_build", "auto_examples", "generated", "_templates", "_static"}
    return {
        str(p.relative_to(DOCS).with_suffix(""))
        for p in DOCS.rglob("*.rst")
        if not skip & set(p.relative_to(DOCS).parts)
    }


def test_every_page_is_in_exactly_one_toctree():
    sources = [DOCS / f"{p}.rst" for p in sorted(_pages())]  # written pages, not the gallery's or autosummary's
    entries = [e for page in sources for e in _toctree_entries(page)]
    counts = {e: entries.count(e) for e in set(entries)}
    assert {e: n for e, n in counts.items() if n > 1} == {}
    missing = _pages() - set(entries) - {"index", "sg_execution_times"}  # the gallery's timing page, generated
    assert missing == set()
    assert {e for e in entries if e != "auto_examples/index"} <= _pages()


def test_navigation_is_captioned_by_kind():
    index = (DOCS / "index.rst").read_text()
    captions = re.findall(r"^   :caption: (.+)$", index, re.M)
    assert captions == ["Tutorials", "How-to guides", "Explanation", "Reference", "Contributing"]
    contributing = _toctree_entries(DOCS / "contributing.rst")
    assert "guide/development" in contributing and "guide/adding_a_law" in contributing
    assert "The module contract" in (DOCS / "guide" / "adding_a_law.rst").read_text()
    assert "module contract" not in (DOCS / "guide" / "laws.rst").read_text()


def test_home_page_links_every_part():
    index = (DOCS / "index.rst").read_text()
    entries = _toctree_entries(DOCS / "index.rst")
    for part in ("guide/index", "auto_examples/index", "explanation", "api/index", "performance", "contributing"):
        assert part in entries, part
    for page in (
        "quickstart",
        "auto_examples/index",
        "guide/index",
        "guide/concepts",
        "guide/laws",
        "paper",
        "api/index",
        "performance",
        "contributing",
    ):
        assert f":doc:`{page}`" in index or f"<{page}>`" in index, page  # "Where to start" links it


def test_gallery_has_the_examples_in_order_with_titles():
    from payloadctl_sphinx import NumberedSortKey

    conf = (DOCS / "conf.py").read_text()
    pattern = re.search(r'"filename_pattern": r"([^"]+)"', conf).group(1)
    scripts = sorted(
        (p.name for p in (ROOT / "examples").glob("*.py") if re.search(pattern, "/" + p.name)),
        key=NumberedSortKey(str(ROOT / "examples")),
    )
    first = [  # numbered: the gallery shows them in this order (plot_10 after plot_9, not after plot_1)
        "plot_1_reproduce_paper.py",
        "plot_2_single_run.py",
        "plot_3_montecarlo.py",
        "plot_4_sweep.py",
        "plot_5_python_control.py",
        "plot_6_gymnasium.py",
        "plot_7_baseline_laws.py",
        "plot_8_two_link_arm.py",
        "plot_9_arm_closed_loop.py",
        "plot_10_realtime_loop.py",
        "plot_11_own_plant.py",
    ]
    assert scripts[: len(first)] == first, scripts
    for name in scripts:
        doc = (ROOT / "examples" / name).read_text().split('"""')[1].strip().splitlines()
        assert len(doc) > 2 and set(doc[1]) == {"="} and len(doc[1]) == len(doc[0]), name
    assert (ROOT / "examples" / "GALLERY_HEADER.rst").exists()


def test_docs_point_inside_the_repository():
    pages = [*DOCS.rglob("*.rst"), *(ROOT / "examples").glob("*.py"), ROOT / "README.md"]
    pages = [p for p in pages if "_build" not in p.parts and "auto_examples" not in p.parts]
    pages = [p for p in pages if "generated" not in p.parts]
    offending = [str(p.relative_to(ROOT)) for p in pages if re.search(r"shared/|PAPER\.md", p.read_text())]
    assert offending == []


# Files that still send readers outside the repository on this branch; the lead owns them (main has fixed both:
# after the merge this set can be emptied).
POINTS_OUTSIDE_PENDING: set[str] = set()  # none left


def test_sources_point_inside_the_repository():
    files = [*(ROOT / "src").rglob("*.py"), *(ROOT / "tests").glob("*.py")]
    offending = {str(p.relative_to(ROOT)) for p in files if re.search(r"shared/|PAPER\.md", p.read_text())}
    offending -= {"tests/test_docs.py", "tests/test_readme.py"}  # they name the pattern they look for
    assert offending <= POINTS_OUTSIDE_PENDING  # no file beyond the known ones


def test_paper_page_numbers_every_equation_it_uses():
    text = (DOCS / "paper.rst").read_text()
    for eq in (1, 2, 5, 6, 7, 13, 14, 23, 28):
        assert re.search(rf"\\qquad \({eq}\)|\\quad \({eq}\)", text), f"eq. ({eq}) is not shown with its number"
    for reading in ("measured output", "p_n = [10, 1]", "Slips in the paper", "What does not reproduce"):
        assert reading in text


# ------------------------------------------------------------------------------------ the guide's code
def test_concepts_code_runs():
    ns: dict = {}
    for i, (lang, code) in enumerate(_blocks(DOCS / "guide" / "concepts.rst")):
        if lang == "python":
            _run(code, ns, f"concepts-{i}")
    assert ns["result"].ok and ns["batch"].ok.all()
    assert ns["payload"](9.99) == 0.35 and ns["payload"](10.0) == 1.6
    assert tuple(ns["afc"].pn()) == pytest.approx((10.0, 1.0))


def test_montecarlo_and_reproduction_code_runs():
    ns: dict = {}
    for page in ("montecarlo", "reproduction"):
        for i, (lang, code) in enumerate(_blocks(DOCS / "guide" / f"{page}.rst")):
            if lang == "python":
                _run(code, ns, f"{page}-{i}")
    assert len(ns["mc"].tables["smc"]["max_abs_error"]) == 64
    assert 0.0 <= ns["summary"]["divergence_rate"] <= 1.0
    assert ns["rep"].table1.row("smc").source == "payloadctl"


def test_interoperability_examples_print_what_the_guide_shows():
    pytest.importorskip("control")
    pytest.importorskip("gymnasium")
    blocks = _blocks(DOCS / "guide" / "interop.rst")
    codes = [c for lang, c in blocks if lang == "python"]
    shown = [c for lang, c in blocks if lang == "text"]
    assert len(codes) == len(shown) == 2
    for i, (code, text) in enumerate(zip(codes, shown, strict=True)):
        printed = _run(code, {}, f"interop-{i}")
        assert printed.strip().splitlines() == text.strip().splitlines()


# ------------------------------------------------------------------------------------- Sphinx helpers
def test_escape_bars_outside_literals_only():
    assert escape_bars("max|e| and |e|ss") == r"max\|e\| and \|e\|ss"
    assert escape_bars("``sum |u_k|`` and :math:`|e|`") == "``sum |u_k|`` and :math:`|e|`"
    assert escape_bars("|e|, ``|x|``, |y|") == r"\|e\|, ``|x|``, \|y\|"
    assert escape_bars("| a | b |") == "| a | b |"  # a grid table row
    assert escape_bars("+---+---+") == "+---+---+"
    assert escape_bars("no bars") == "no bars"


def test_keep_sentence_protects_periods_inside_literals():
    assert keep_sentence("Runs ``start .. stop`` of it. Then") == "Runs ``start ..\u2060 stop`` of it. Then"
    assert keep_sentence("``w . phi`` ends. Here") == "``w .\u2060 phi`` ends. Here"
    assert not re.search(r"\.\s", keep_sentence("``w . phi``"))  # autosummary's sentence end


# ------------------------------------------------------------------------------------ release files
def test_license_is_mit_for_the_developers():
    text = (ROOT / "LICENSE").read_text()
    assert text.startswith("MIT License")
    assert "Copyright (c) 2026 payloadctl developers" in text
    assert 'THE SOFTWARE IS PROVIDED "AS IS"' in text
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert project["license"] == "MIT" and project["license-files"] == ["LICENSE"]


def test_citation_names_the_software_and_the_paper():
    yaml = pytest.importorskip("yaml")
    cff = yaml.safe_load((ROOT / "CITATION.cff").read_text())
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert cff["cff-version"] == "1.2.0" and cff["type"] == "software" and cff["license"] == "MIT"
    assert cff["version"] == project["version"]
    (paper,) = cff["references"]
    assert [a["family-names"] for a in paper["authors"]] == ["Beyhan", "Lendek", "Babuška", "Wisse", "Alci"]
    assert paper["year"] == 2011 and "CDC-ECC" in paper["collection-title"]


def test_package_ships_py_typed_and_a_changelog():
    assert (ROOT / "src" / "payloadctl" / "py.typed").exists()
    data = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["payloadctl"]
    assert "py.typed" in data
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    assert f"## {project['version']}" in (ROOT / "CHANGELOG.md").read_text()


def test_docs_extra_has_what_the_build_and_the_gallery_import():
    extras = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"]
    names = {re.split(r"[<>=\[]", d)[0] for d in extras["docs"]}
    assert {"sphinx", "pydata-sphinx-theme", "sphinx-gallery", "numpydoc", "control", "gymnasium"} <= names
    assert "myst-parser" in names  # BENCHMARKS.md on the performance page
    ci = (ROOT / ".ci" / "run").read_text()
    assert 'pip install -e ".[docs]"' in ci
    assert "sphinx-build -W --keep-going -b html docs docs/_build/html" in ci
