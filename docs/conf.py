"""Sphinx configuration of the payloadctl documentation.

Built by ``.ci/run`` as ``sphinx-build -W --keep-going -b html docs docs/_build/html``.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))  # document this tree, whatever payloadctl is installed
sys.path.insert(0, str(ROOT / "docs" / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

import payloadctl  # noqa: E402

project = "payloadctl"
author = "payloadctl developers"
copyright = "2026, payloadctl developers"
release = version = payloadctl.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "matplotlib.sphinxext.plot_directive",
    "myst_parser",
    "payloadctl_sphinx",
    "payloadctl_cli",
]

# -- maths: MathJax from this tree, not from a CDN (the site reads offline) --------------------------------------------
# docs/_static/mathjax/tex-svg-full.js is the npm package mathjax 3.2.2's single self-contained file (TeX input, SVG
# output, no fonts to fetch); a relative mathjax_path is resolved against _static.
mathjax_path = "mathjax/tex-svg-full.js"

exclude_patterns = ["_build", "_static", "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip"]
source_suffix = {".rst": "restructuredtext"}  # Markdown only where a page includes it (BENCHMARKS.md)
templates_path = ["_templates"]

# -- cross-references: a broken one fails the build ----------------------------------------------------------------
nitpicky = True
# No exceptions are needed: parameter types are plain text (numpydoc_xref_param_type = False), signatures carry
# no type hints (autodoc_typehints = "none"), and the docstrings name other libraries' objects in literals. There
# is no intersphinx (the build runs without network), so a reference to another library's object could not
# resolve: add a pattern here for it, with the reason, rather than turning nitpicky off.
nitpick_ignore_regex: list[tuple[str, str]] = []

# -- API reference -----------------------------------------------------------------------------------------------------
autosummary_generate = True
autosummary_imported_members = True
autodoc_typehints = "none"  # numpydoc sections carry the types with units and shapes; hints would repeat them
autodoc_member_order = "bysource"
numpydoc_show_class_members = False  # members are listed by the autosummary class template
numpydoc_xref_param_type = False  # parameter types are prose ("float, s"), not references
numpydoc_validation_checks: set[str] = set()  # tests/test_docstrings.py validates the public API instead

# -- gallery ---------------------------------------------------------------------------------------------------------


sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    # the other scripts in examples/ (a user's plant file) are not gallery pages
    "ignore_pattern": r"(?:^|[/\\])(?!plot_)[^/\\]*\.py$",
    # payloadctl's scraper first: it must see the block's pyplot figures while they are still open, to leave them
    # to the matplotlib scraper (which saves and closes them)
    "image_scrapers": ("payloadctl_sphinx", "matplotlib"),
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "payloadctl_sphinx.NumberedSortKey",  # plot_10 after plot_9
    "reset_modules": ("matplotlib",),
    "abort_on_example_error": False,
    "only_warn_on_example_error": False,
    # "Examples using X": the API pages and the guides' minigallery directives list the examples that call X
    "doc_module": ("payloadctl",),
    "backreferences_dir": "api/generated/backreferences",
    "inspect_global_variables": False,
    # one example at a time (no "parallel"): the real-time example's loop must have a core to itself
}

# -- figures drawn at build time (``.. plot::`` in the guides) ------------------------------------------------------
plot_include_source = False
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 110)]
plot_rcparams = {"figure.autolayout": True}

# -- HTML --------------------------------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = f"payloadctl {release}"
html_theme_options = {
    "navigation_with_keys": False,
    "show_toc_level": 2,
    "header_links_before_dropdown": 7,
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
    # the gallery's printed tables are about 100 characters wide: give its pages the right-hand column too
    "secondary_sidebar_items": {
        "index": ["page-toc", "sourcelink"],
        "quickstart": ["page-toc", "sourcelink"],
        "paper": ["page-toc", "sourcelink"],
        "explanation": ["page-toc", "sourcelink"],
        "performance": ["page-toc", "sourcelink"],
        "contributing": ["page-toc", "sourcelink"],
        "guide/*": ["page-toc", "sourcelink"],
        "api/**": ["page-toc", "sourcelink"],
        "auto_examples/*": [],
    },
}
html_sidebars: dict[str, list[str]] = {
    "paper": [],
    "quickstart": [],
    "performance": [],
}  # pages with no children: no empty left column
html_static_path = ["_static"]
html_css_files = ["payloadctl.css"]
