"""Every public name has a numpydoc docstring that says how to call it and what it gives back.

Public names are those that ``payloadctl/__init__.py`` and each subpackage's ``__init__`` export (``__all__`` where
it is defined, the re-exported names otherwise). Validation uses ``numpydoc.validate.validate`` with the checks
in :data:`CHECKS`; every public name must also appear in the API reference (``docs/api/*.rst``).
"""

from __future__ import annotations

import enum
import importlib
import inspect
import re
import types
from pathlib import Path

import pytest

from payloadctl.laws import LAWS

validate = pytest.importorskip("numpydoc.validate").validate

ROOT = Path(__file__).resolve().parents[1]

PACKAGES = (
    "payloadctl",
    "payloadctl.arms",
    "payloadctl.cli",
    "payloadctl.controllers",
    "payloadctl.feasibility",
    "payloadctl.identification",
    "payloadctl.interop",
    "payloadctl.montecarlo",
    "payloadctl.plotting",
    "payloadctl.realtime",
    "payloadctl.simulation",
    "payloadctl.sweep",
    "payloadctl.tuning",
    "payloadctl.lawspec",  # after tuning: Range is documented as payloadctl.tuning.Range
    "payloadctl.laws",
)

# The checks that tell a user how to call a name and what it returns. Style checks (SS05 verb form, PR09 final
# period, GL01/GL02 blank lines, ES01 extended summary, SA01 See Also, EX01 Examples) are left out: they are
# taste, they would fail most docstrings of the project, and fixing them would tell a user nothing more.
CHECKS = {
    "GL08": "the object has no docstring",
    "PR01": "a parameter is not documented",
    "PR02": "a documented parameter does not exist (a stale docstring)",
    "RT01": "no Returns section although it returns something",
}


def _ours(obj) -> bool:
    """False for a class or function imported from another library (``Callable`` for an annotation)."""
    if inspect.isclass(obj) or inspect.isfunction(obj):
        return obj.__module__.split(".")[0] == "payloadctl"
    return True


def public_names() -> dict[str, object]:
    """``{public name: object}`` for every name the packages export; an object exported twice counts once."""
    out: dict[str, object] = {}
    seen: set[int] = set()
    for pkg in PACKAGES:
        mod = importlib.import_module(pkg)
        names = getattr(mod, "__all__", None)
        if names is None:  # the names the package's __init__ imports or defines
            names = [n for n, o in vars(mod).items() if not n.startswith("_") and not inspect.ismodule(o)]
            names = [n for n in names if n != "annotations"]  # from __future__ import annotations
            names = [n for n in names if _ours(vars(mod)[n])]
        for n in names:
            obj = getattr(mod, n)
            if inspect.isclass(obj) or inspect.isfunction(obj):
                if id(obj) in seen:
                    continue
                seen.add(id(obj))
            out[f"{pkg}.{n}"] = obj
    return out


NAMES = public_names()
CALLABLES = {n: o for n, o in NAMES.items() if inspect.isclass(o) or inspect.isfunction(o)}


def canonical(obj) -> str:
    return f"{obj.__module__}.{obj.__qualname__}"


def failures(obj) -> list[str]:
    """The :data:`CHECKS` that numpydoc finds failing for ``obj``."""
    result = validate(canonical(obj))
    found = [f"{code}: {msg}" for code, msg in result["errors"] if code in CHECKS]
    if inspect.isclass(obj) and issubclass(obj, enum.Enum):
        # an Enum's signature is the functional API (value, names, module, ...): its members document it
        found = [f for f in found if not f.startswith("PR01")]
    return found


def test_the_public_api_is_found():
    assert {"payloadctl.simulate", "payloadctl.DelftArm", "payloadctl.sweep.run_sweep"} <= set(CALLABLES)
    assert "payloadctl.interop.PayloadEnv" in CALLABLES  # lazily imported names count too
    assert len(CALLABLES) > 50


@pytest.mark.parametrize("name", sorted(CALLABLES))
def test_public_name_passes_numpydoc_validation(name):
    # GL08 is the docstring's presence: a name without one fails here
    assert failures(CALLABLES[name]) == [], name


def documented_names() -> set[str]:
    """Every name the API reference (``docs/api/*.rst``) documents, in full (``payloadctl.controllers.PID``)."""
    text = "\n".join(p.read_text() for p in sorted((ROOT / "docs" / "api").glob("*.rst")))
    documented = set()
    module = None
    for line in text.splitlines():
        if m := re.match(r"\.\. currentmodule:: (\S+)", line):
            module = m.group(1)
        elif m := re.match(r"\.\. auto(?:data|class|function):: (\S+)", line):
            name = m.group(1)
            documented.add(name if name.startswith("payloadctl.") else f"{module}.{name}")
        elif module and (m := re.match(r"   ([A-Za-z_][A-Za-z0-9_]*)$", line)):
            documented.add(f"{module}.{m.group(1)}")
    return documented


def test_every_public_name_is_in_the_api_reference():
    documented = documented_names()
    missing = [
        n for n, obj in NAMES.items() if n not in documented and not isinstance(obj, types.UnionType | type(None))
    ]
    assert missing == []


@pytest.mark.parametrize("spec", LAWS, ids=[s.name for s in LAWS])
def test_every_law_is_in_the_api_reference(spec):
    """Each law of the one list (``payloadctl.laws.LAWS``) has its class in the API reference."""
    found = [n for n in documented_names() if n.rsplit(".", 1)[-1] == spec.cls.__name__]
    assert any(
        getattr(importlib.import_module(n.rsplit(".", 1)[0]), spec.cls.__name__, None) is spec.cls for n in found
    )
