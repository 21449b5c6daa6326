"""Sphinx helpers of the payloadctl documentation: a gallery figure scraper and plain-text |x| in docstrings."""

from __future__ import annotations

import dataclasses
import re
import weakref

_SEEN: weakref.WeakSet = weakref.WeakSet()
_SPLIT = re.compile(r"(``.*?``|`[^`]*`)")  # literals and interpreted text, kept as they are
_GRID_ROW = re.compile(r"^\s*(\+[-=+]+\+|\| .* \|)\s*$")  # a line of a grid table


def figure_scraper(block, block_vars, gallery_conf):
    """Save the matplotlib Figures a gallery block created without pyplot, each once.

    ``payloadctl.plotting`` builds ``Figure`` objects directly (no global pyplot state), which sphinx-gallery's
    own matplotlib scraper does not see; this one finds them in the example's namespace, in order. A figure made
    with pyplot is the matplotlib scraper's, which saves it and then closes it; a closed pyplot figure has no
    manager either, so a test on the manager alone saved every pyplot figure a second time. This scraper
    therefore runs before the matplotlib one (``image_scrapers`` in ``conf.py``), while the block's pyplot
    figures are still open, and remembers each as seen without saving it; a figure pyplot has numbered
    (``Figure.number``) is skipped too.
    """
    from matplotlib.figure import Figure
    from sphinx_gallery.scrapers import figure_rst

    paths = []
    for value in list(block_vars["example_globals"].values()):
        if not isinstance(value, Figure) or value in _SEEN:
            continue
        _SEEN.add(value)
        if value.canvas.manager is not None or getattr(value, "number", None) is not None:
            continue  # made by pyplot
        path = next(block_vars["image_path_iterator"])
        value.savefig(path, dpi=90)
        paths.append(path)
    return figure_rst(paths, gallery_conf["src_dir"])


class NumberedSortKey:
    """The gallery's order: by the number in ``plot_<n>[letter]_...py`` (``plot_10`` after ``plot_9`` and
    ``plot_9b``, not after ``plot_1``).

    sphinx-gallery calls it with the examples folder, then with each file name (``within_subsection_order`` in
    ``conf.py``).
    """

    def __init__(self, src_dir: str) -> None:
        self.src_dir = src_dir

    def __call__(self, filename: str) -> tuple:
        m = re.match(r"plot_(\d+)([a-z]?)_", filename)  # plot_9b_... after plot_9_..., before plot_10_...
        return (int(m.group(1)), m.group(2), filename) if m else (1_000_000, "", filename)

    def __repr__(self) -> str:
        return f"<{self.__class__.__name__}>"


def _get_sg_image_scraper():
    """Entry point by which sphinx-gallery loads :func:`figure_scraper` from its module name."""
    return figure_scraper


def escape_bars(line: str) -> str:
    """Escape ``|`` outside literals, so that plain-text ``|e|`` is not read as a substitution reference.

    Docstrings write absolute values as ``max|e|`` (readable in ``help()``); in reST that would be a
    substitution. Lines of grid tables (``+---+`` and ``| a | b |``) are left alone.
    """
    if "|" not in line or _GRID_ROW.match(line):
        return line
    parts = _SPLIT.split(line)
    return "".join(p if i % 2 else p.replace("|", r"\|") for i, p in enumerate(parts))


_LITERAL = re.compile(r"``.*?``")
_BARE_ATTR = re.compile(r":attr:`([A-Za-z_]\w*)`")


def keep_sentence(line: str) -> str:
    """Inside a ``literal``, a word joiner (U+2060) goes between a period and the space after it.

    autosummary cuts a docstring's first sentence at the first period followed by white space; one inside a
    literal (``start .. stop``, ``w . phi``) would cut the literal in two. The word joiner is not white space
    and is invisible on the page.
    """
    return _LITERAL.sub(lambda m: m.group(0).replace(". ", ".\u2060 "), line)


def _process_docstring(app, what, name, obj, options, lines) -> None:
    if what in ("data", "attribute") and _type_docstring(obj, lines):
        lines[:] = []  # a constant without a docstring of its own: not its type's ("Built-in immutable sequence")
        return
    lines[:] = [keep_sentence(escape_bars(line)) for line in lines]


def _type_docstring(obj, lines) -> bool:
    """Whether ``lines`` are the docstring of ``obj``'s type (a tuple, a dict, ...) rather than of ``obj``."""
    import inspect

    doc = inspect.getdoc(type(obj)) if type(obj).__module__ == "builtins" else None
    return bool(doc) and "\n".join(lines).strip() == doc.strip()


def _import(name: str):
    import importlib

    parts = name.split(".")
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return None
        return obj
    return None


def _resolve_alias(app, env, node, contnode):
    """Resolve a Python reference that names a documented object by another of its public names.

    ``payloadctl.controllers.Switching`` is documented once, as ``payloadctl.Switching``; a docstring that
    writes the longer name still links to it. A bare or partial name (``BatchResult``, ``SimulationResult.ok``)
    resolves when exactly one documented object ends with it. Anything else stays unresolved, and the nitpicky
    build fails on it.
    """
    if node.get("refdomain") != "py":
        return None
    domain = env.get_domain("py")
    target = node["reftarget"]
    if not target.startswith("payloadctl."):  # a bare or partial name (``BatchResult``, ``SimulationResult.ok``)
        # one object may be registered under two names (autodoc's :canonical: alias): count places, not names
        matches = {(e.docname, e.node_id): n for n, e in domain.objects.items() if n.endswith("." + target)}
        module, cls = node.get("py:module") or "", node.get("py:class") or ""
        own = f"{module}.{cls}" if module and cls else ""
        mine = {k: n for k, n in matches.items() if own and n == f"{own}.{target}"}
        if mine:  # the name of the class whose docstring this is
            matches = mine
        elif own and own in domain.objects and "." not in target:
            matches = {(0, 0): own}  # an attribute of that class without an entry of its own: its class's page
        if len(matches) == 1:
            target = next(iter(matches.values()))
        else:
            return None
    else:
        obj = _import(target)
        if obj is None:  # a dataclass field (no class attribute to import): the link goes to its class
            owner, _, field = target.rpartition(".")
            cls = _import(owner)
            if dataclasses.is_dataclass(cls) and field in {f.name for f in dataclasses.fields(cls)}:
                obj = cls
            else:  # a name of a subpackage's module (``payloadctl.learning.X`` for ``payloadctl.learning.m.X``)
                found = {n for n in domain.objects if n.startswith(owner + ".") and n.endswith("." + field)}
                if len(found) != 1:
                    return None
                obj = _import(next(iter(found)))
                if obj is None:
                    return None
        cache = env.app.__dict__.setdefault("_payloadctl_objects", {})
        if not cache:
            for name in domain.objects:
                o = _import(name) if name.startswith("payloadctl.") else None
                if o is not None and not isinstance(o, (int, float, str, tuple, dict)):
                    cache.setdefault(id(o), name)
        target = cache.get(id(obj))
        if target is None:  # a method (a new bound object at every access): its class's documented name
            tail = ".".join(target_parts := node["reftarget"].split(".")[-2:])
            found = {(e.docname, e.node_id): n for n, e in domain.objects.items() if n.endswith("." + tail)}
            if len(target_parts) < 2 or len(found) != 1:
                return None
            target = next(iter(found.values()))
    entry = domain.objects[target]
    from sphinx.util.nodes import make_refnode

    return make_refnode(app.builder, node["refdoc"], entry.docname, entry.node_id, contnode, target)


def _summaries_keep_literals() -> None:
    """Apply the same filters to the docstring lines autosummary reads for its one-line summaries.

    autosummary takes those lines straight from the object (no ``autodoc-process-docstring`` event), so its
    summary extractor is wrapped once.
    """
    from sphinx.ext import autosummary

    original = autosummary.extract_summary
    if getattr(original, "_payloadctl", False):
        return

    def extract_summary(doc, settings):
        # a bare :attr:`x` names an attribute of the summarised class, which the summary table cannot resolve
        doc = [_BARE_ATTR.sub(r"``\1``", keep_sentence(escape_bars(line))) for line in doc]
        return original(doc, settings)

    extract_summary._payloadctl = True  # type: ignore[attr-defined]
    autosummary.extract_summary = extract_summary


def setup(app):
    """Register the docstring filter (before numpydoc's, which reads the escaped text)."""
    _summaries_keep_literals()
    app.connect("autodoc-process-docstring", _process_docstring, priority=400)
    app.connect("missing-reference", _resolve_alias)
    return {"parallel_read_safe": True, "parallel_write_safe": True}
