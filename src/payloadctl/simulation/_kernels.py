"""Which compiled loop runs a plant: the cached built-in one, or the same code rebound to user plant functions.

Built-in plants dispatch on an integer kind inside cached kernels. An :class:`InputAffinePlant` brings its own
numba functions ``f(x, m)`` and ``g(x, m)``: the loop's plant-dependent functions are recreated from their own
code objects with ``plant_fg`` / ``plant_accel`` bound to the user's functions, then compiled: the plant's own
integration once per plant, the loop once per plant and law. They are cached on disk under the plant's
fingerprint (``_fingerprint``: the functions' code, the globals and closures they read, their callees), so
another process with the same plant functions loads them; a plant without a fingerprint is compiled in each
process.
"""

from __future__ import annotations

import ast
import hashlib
import types
from pathlib import Path
from types import SimpleNamespace

import numba

from .._jit import python_function
from ..plants import GENERIC
from . import _loop
from ._fingerprint import fingerprint

_BUILTIN = SimpleNamespace(
    **{name: getattr(_loop, name) for name in _loop._PLANT_DEPENDENT if name not in _loop._LAW_DEPENDENT}
)
_CACHE: dict = {}
_PLANT_CACHE: dict = {}
_PLANT_TAG: dict = {}  # user plant functions -> (tag of their compiled copies, cached on disk)


def _options(kernel) -> dict:
    """A kernel's numba options, to compile a copy of it with (none for a plain function)."""
    return {k: v for k, v in getattr(kernel, "targetoptions", {}).items() if k != "nopython"}


def _fresh(f):
    """A new numba dispatcher of ``f`` (a function or a dispatcher, with its options): compiled when first called,
    from the values its globals have then, whatever an earlier compilation of ``f`` froze."""
    return numba.njit(**_options(f))(python_function(f))


def _user_plant_functions(f, g):
    fj, gj = _fresh(f), _fresh(g)  # compiled with the loop: its fingerprint holds the globals they read then

    def plant_fg(kind, p, x, l, lanes, m):
        xl = x[l::lanes]  # lane l's state
        return fj(xl, m), gj(xl, m)

    def plant_accel(kind, p, x, l, lanes, u, m, tau):
        xl = x[l::lanes]
        return fj(xl, m) + gj(xl, m) * u

    return numba.njit(plant_fg, inline="always"), numba.njit(plant_accel, inline="always")


def _rebind(functions: dict, module_globals: dict, replacements: dict, options: dict, tag: str) -> dict:
    """Recreate ``functions`` (name -> kernel) with globals where ``replacements`` override the module's.

    Each keeps its kernel's numba options (inlining, error model), updated by ``options[name]``; in order, so a
    later function calls the recreated earlier ones. The copies are named ``<name>__<tag>``: under its own name a
    copy would share the compiled symbol of the cached original, and a cached caller loaded later in the same
    process could then call the copy (a user plant) in place of the built-in kernel.
    """
    g = dict(module_globals)
    g.update(replacements)
    out = {}
    for name, kernel in functions.items():
        py = python_function(kernel)
        fn = types.FunctionType(py.__code__, g, f"{name}__{tag}", py.__defaults__, py.__closure__)
        fn.__qualname__ = f"{py.__qualname__}__{tag}"
        opts = _options(kernel)
        opts.update(options.get(name, {}))
        out[name] = numba.njit(**opts)(fn)
        g[name] = out[name]
    return out


def _imported_files(path: Path, root: Path) -> list[Path]:
    """The files of the modules that the source at ``path`` imports, anywhere in it (inside functions too):
    relative imports resolved from its folder, absolute ones of ``payloadctl`` (``root``, the package's folder).
    A package named by ``from .pkg import x`` counts as its ``__init__.py``; ``from . import mod`` as ``mod``."""
    out = []
    for node in ast.walk(ast.parse(path.read_bytes())):
        if isinstance(node, ast.Import):
            bases = [(root.parent, a.name.split(".")) for a in node.names if a.name.split(".")[0] == root.name]
        elif isinstance(node, ast.ImportFrom) and node.level:
            folder = path.parent
            for _ in range(node.level - 1):
                folder = folder.parent
            parts = node.module.split(".") if node.module else []
            bases = [(folder, parts)] if parts else [(folder, [a.name]) for a in node.names]
            bases += [(folder, [*parts, a.name]) for a in node.names] if parts else []
        elif isinstance(node, ast.ImportFrom) and node.module and node.module.split(".")[0] == root.name:
            parts = node.module.split(".")
            bases = [(root.parent, parts), *[(root.parent, [*parts, a.name]) for a in node.names]]
        else:
            continue
        for folder, parts in bases:
            target = folder.joinpath(*parts)
            for f in (target.with_suffix(".py"), target / "__init__.py"):
                if f.is_file():
                    out.append(f.resolve())
    return out


def law_sources(path) -> list[Path]:
    """The source files a law module's compiled loop may inline: its own file and every module it imports, at any
    depth, of its own distribution or of ``payloadctl`` (sorted; the other laws' files only if it imports them).

    Parameters
    ----------
    path : str or Path
        The law module's file.

    Returns
    -------
    list of Path
    """
    root = Path(__file__).resolve().parents[1]
    seen: set[Path] = set()
    todo = [Path(path).resolve()]
    while todo:
        f = todo.pop()
        if f not in seen:
            seen.add(f)
            todo += _imported_files(f, root)
    return sorted(seen)


def loop_sources(path) -> list[Path]:
    """Every source file a law's compiled loop is built from: the law's (:func:`law_sources`), the loop's own (its
    pieces in modules of their own, found from ``_loop.py``'s imports: numba checks only ``_loop.py`` itself for
    staleness), the fuzzy basis and this module (a user plant's functions are wrapped here).

    Parameters
    ----------
    path : str or Path
        The law module's file.

    Returns
    -------
    list of Path
        Sorted, resolved.
    """
    package = Path(__file__).resolve().parents[1]
    files = {*law_sources(path), *law_sources(Path(__file__).with_name("_loop.py"))}
    return sorted(files | {(package / "fuzzy.py").resolve(), Path(__file__).resolve()})


def _law_tag(law) -> str:
    """A name for the law's compiled loop: its module's name and a digest of :func:`loop_sources`. A changed law
    or loop piece so gets a fresh cache entry, and a change to one law leaves every other law's loop in the
    cache."""
    name = law.__name__.rsplit(".", 1)[-1]
    path = getattr(law, "__file__", None)
    if not path:
        return f"{name}_nosource"
    files = loop_sources(path)
    for part in getattr(law, "PARTS", ()):  # a composite law's sub-laws, whose kernels its own call
        part_path = getattr(part, "__file__", None)
        if not part_path:
            return f"{name}_nosource"
        files += law_sources(part_path)
    digest = hashlib.sha1()
    for f in files:
        if f.exists():
            digest.update(f.read_bytes())
    return f"{name}_{digest.hexdigest()[:10]}"


def _law_globals(law) -> dict:
    """The loop's globals bound to one law: its module, whether it reads the model's payload sensitivities
    (``MODEL_SENSITIVITY``, default False), whether it can have a model plant at all (``USES_MODEL``,
    default True; False drops the model rows from its loop when numba compiles it) and the inputs it commands
    (``INPUTS``, default 1; the loop's token ``_INPUTS``)."""
    return {
        "law": law,
        "_SENSITIVITY": bool(getattr(law, "MODEL_SENSITIVITY", False)),
        "_USES_MODEL": bool(getattr(law, "USES_MODEL", True)),
        "_INPUTS": (0.0,) * law_inputs(law),
        "_SECOND_INPUT": law_inputs(law) > 1,
    }


def law_inputs(law) -> int:
    """The number of plant inputs a law's kernel module commands: its ``INPUTS``, 1 when it declares none.

    Parameters
    ----------
    law : module
        A control law's kernel module (``controller.kernels``).

    Returns
    -------
    int
        1 or 2.

    Raises
    ------
    ValueError
        For another value (the loop knows a first input u and a second one, a torque).
    """
    inputs = getattr(law, "INPUTS", 1)
    if isinstance(inputs, bool) or inputs not in (1, 2):
        raise ValueError(f"law {law.__name__}: INPUTS={inputs!r} is not allowed; allowed: 1 or 2")
    return int(inputs)


def kernels_for(plant, law) -> SimpleNamespace:
    """Namespace with ``run_lanes``, ``integrate_sample`` and ``_rk4_step`` able to run ``plant`` under ``law``.

    ``law`` is a control law's kernel module (``controller.kernels``): ``run_lanes`` is compiled against it, once
    per law (cached on disk for built-in plants), so a new law needs no change to the loop and no law's code
    is compiled into another's loop.
    """
    if plant.kind != GENERIC:
        key: tuple = (None, law)  # a built-in plant; a generic one is keyed by its functions below
        if key not in _CACHE:
            tag = _law_tag(law)
            names = {n: getattr(_loop, n) for n in _loop._LAW_DEPENDENT}
            # cached on disk under the tag (numba's decorator keeps ``cache`` out of ``targetoptions``, so the
            # copies must ask for it again)
            loop = _rebind(names, vars(_loop), _law_globals(law), {n: {"cache": True} for n in names}, tag)
            _CACHE[key] = SimpleNamespace(**{**vars(_BUILTIN), **loop})
        return _CACHE[key]
    fg = (plant.f_function, plant.g_function)
    key = (fg, law)
    if key not in _CACHE:
        # the plant's own kernels (its RK4 and integration, no law in them) are compiled once for every law that
        # runs the plant; only the law's loop and model rows are rebound per law
        own = plant_kernels(plant)
        names = {n: getattr(_loop, n) for n in _loop._LAW_DEPENDENT}
        tag, cache = _PLANT_TAG[fg]  # the plant's fingerprint when its functions were wrapped (or a unique tag)
        options = {n: {"cache": True} for n in names} if cache else {}
        loop = _rebind(
            names,
            vars(_loop),
            {**vars(own), **_law_globals(law)},  # the plant functions and its kernels, the law
            options,
            f"{tag}_{_law_tag(law)}",
        )
        _CACHE[key] = SimpleNamespace(**vars(own), **loop)
    return _CACHE[key]


def _user_tag(fg) -> tuple[str, bool]:
    """The tag of a user plant's functions ``fg`` and whether their copies are cached on disk: the plant's
    fingerprint, or, without one, a tag unique in this process and no cache. Each copy's name adds the digest of
    the package sources it may inline (:func:`_law_tag`: of the law's for a loop, of ``_loop``'s for the plant's
    own kernels)."""
    digest = fingerprint(*fg)
    if digest is None:
        return f"user_plant_{len(_PLANT_TAG)}", False
    return f"user_plant_{digest}", True


def plant_kernels(plant) -> SimpleNamespace:
    """Namespace with the plant-only kernels (``integrate_sample``, ``_rk4_step``, ...) for ``plant``: those need
    no control law (the simulated servo, the Gymnasium environment, the integrator's order test)."""
    if plant.kind != GENERIC:
        return _BUILTIN
    fg = (plant.f_function, plant.g_function)
    if fg not in _PLANT_CACHE:
        _PLANT_TAG[fg] = tag, cache = _user_tag(fg)  # before the functions are compiled, so they read the same
        plant_fg, accel = _user_plant_functions(*fg)
        names = {n: getattr(_loop, n) for n in _loop._PLANT_DEPENDENT if n not in _loop._LAW_DEPENDENT}
        options = {n: {"cache": True} for n in names} if cache else {}
        replacements = {"plant_fg": plant_fg, "plant_accel": accel}
        own = _rebind(names, vars(_loop), replacements, options, f"{tag}_{_law_tag(_loop)}")
        _PLANT_CACHE[fg] = SimpleNamespace(plant_fg=plant_fg, plant_accel=accel, **own)
    return _PLANT_CACHE[fg]
