"""The package's import graph: no module imports itself through others, and no private module leaks out.

The graph is read from the sources with ``ast`` (nothing is imported): an edge for every ``import`` and
``from ... import`` statement anywhere in a module (at the top, inside a function or a class), relative imports
resolved against the module's package; ``from P import x`` is an edge to ``P.x`` when that is a submodule, else to
``P`` (whose ``__init__`` defines ``x``).
An import under ``if TYPE_CHECKING:`` never runs and adds no edge. Importing ``P.m`` runs ``P/__init__.py`` first;
that implied edge is left out (else every module would close a circle through the top package), so a package's
``__init__`` that imports its own modules is a circle only when one of them imports the package back.

A private module is one whose name starts with ``_`` (``payloadctl.simulation._loop``): it belongs to the package
it sits in (``payloadctl.simulation``), whose modules and subpackages may import it; a module outside that package
importing it is a private import.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[1] / "src"
TOP = "payloadctl"

# Packages share the engine through its public module ``payloadctl.simulation.engine`` and the arms' warm-up list
# through ``payloadctl.arms.callees``: no package imports another's private modules (top-level private modules of
# ``payloadctl`` itself, such as ``_jit`` and ``_validate``, serve every package). A new cross-package private import
# fails the test below.
ALLOWED_PRIVATE: set[tuple[str, str]] = set()
"""``(importer, private module)`` pairs allowed to cross a package boundary: none."""


def _module_names() -> dict[str, Path]:
    """Dotted name -> file of every module of the package (a package by its ``__init__``)."""
    out = {}
    for path in sorted((SRC / TOP).rglob("*.py")):
        parts = list(path.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        out[".".join(parts)] = path
    return out


MODULES = _module_names()


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def _imports(node: ast.AST):
    """Every import statement in ``node`` except those under ``if TYPE_CHECKING:`` (its ``else`` counts)."""
    if isinstance(node, ast.Import | ast.ImportFrom):
        yield node
    elif isinstance(node, ast.If) and _is_type_checking(node.test):
        for child in node.orelse:
            yield from _imports(child)
    else:
        for child in ast.iter_child_nodes(node):
            yield from _imports(child)


def _targets(name: str, node: ast.Import | ast.ImportFrom) -> set[str]:
    """The package's modules that the statement ``node`` in module ``name`` imports."""
    if isinstance(node, ast.Import):
        found = {a.name for a in node.names}
    else:
        package = name if MODULES[name].name == "__init__.py" else name.rpartition(".")[0]
        if node.level:
            base = package.split(".")
            base = base[: len(base) - (node.level - 1)]
            source = ".".join(base + ([node.module] if node.module else []))
        else:
            source = node.module or ""
        # ``from P import x``: the submodule P.x if there is one, else a name of P's own module
        found = {f"{source}.{a.name}" if f"{source}.{a.name}" in MODULES else source for a in node.names}
    return {m for m in found if m in MODULES}


def import_graph() -> dict[str, set[str]]:
    """Module -> the package's modules it imports (see the module docstring)."""
    graph = {}
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(), str(path))
        graph[name] = set().union(*(_targets(name, n) for n in _imports(tree))) - {name}
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of ``graph`` with more than one module (each sorted), by Tarjan."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return sorted(out)


def owner(module: str) -> str | None:
    """The package a private module belongs to (the part before its first ``_`` name), None for a public one."""
    parts = module.split(".")
    for i, part in enumerate(parts):
        if part.startswith("_") and not part.startswith("__"):
            return ".".join(parts[:i])
    return None


def private_imports(graph: dict[str, set[str]]) -> set[tuple[str, str]]:
    """``(importer, private module)`` for every import of a private module from outside its package."""
    out = set()
    for name, targets in graph.items():
        for target in targets:
            package = owner(target)
            if package is not None and name != package and not name.startswith(package + "."):
                out.add((name, target))
    return out


GRAPH = import_graph()


def test_the_graph_sees_the_package():
    """The parser finds the modules and the kinds of import the tests below rely on."""
    assert {"payloadctl.simulation._loop", "payloadctl.arms", "payloadctl.cli.arm_cmds"} <= set(GRAPH)
    assert "payloadctl.simulation.batch" in GRAPH["payloadctl.simulation"]  # from .batch import ...
    assert "payloadctl._validate" in GRAPH["payloadctl.tuning.compare"]  # from .. import _validate
    assert "payloadctl.simulation._loop" in GRAPH["payloadctl.simulation.batch"]  # from ._loop import ...


def test_the_cycle_finder_finds_a_cycle():
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]
    assert cycles({"a": {"b"}, "b": set()}) == []


def test_no_import_cycle():
    """No module imports itself through others, counting the imports inside functions."""
    found = cycles(GRAPH)
    assert not found, "import cycles (strongly connected modules):\n" + "\n".join(" <-> ".join(c) for c in found)


@pytest.mark.parametrize(
    ("module", "expected"),
    [("payloadctl.simulation._loop", "payloadctl.simulation"), ("payloadctl._io", "payloadctl"),
     ("payloadctl.arms.control", None), ("payloadctl.cli.__main__", None)],
)  # fmt: skip
def test_owner(module, expected):
    assert owner(module) == expected


def test_no_private_module_imported_from_outside_its_package():
    """A package's ``_private`` modules are imported by its own modules only (e.g. not ``simulation._loop`` from
    ``arms``); :data:`ALLOWED_PRIVATE` lists the exceptions."""
    found = private_imports(GRAPH)
    new = sorted(found - ALLOWED_PRIVATE)
    assert not new, "private modules imported from outside their package:\n" + "\n".join(f"{a} -> {b}" for a, b in new)
    stale = sorted(ALLOWED_PRIVATE - found)
    assert not stale, f"allowed but no longer imported (remove from ALLOWED_PRIVATE): {stale}"
