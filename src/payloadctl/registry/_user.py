"""Scenarios of one's own: import paths (``package.module:name``, ``path/file.py:name``) and scenario files made
objects (the registry's part for what a user brings; :mod:`payloadctl.registry` re-exports it)."""

from __future__ import annotations

import importlib
import importlib.util
import os
import sys
from pathlib import Path

from .. import scenarios as sc
from ._sets import SWITCHING, apply, settable_keys


def import_object(text: str, folder: Path | None = None, what: str = "object"):
    """The object an import path names: ``package.module:name`` or ``path/to/file.py:name`` (``name`` may be dotted).

    Parameters
    ----------
    text : str
        The import path.
    folder : Path or None
        Folder a relative ``file.py`` is taken from (None: the working folder).
    what : str
        What the path stands for, in messages (``scenario``, ``plant.f_function``).

    Returns
    -------
    object

    Raises
    ------
    ValueError
        One line naming the path: malformed, a module or file that does not import (with the error), or no such
        name in it.
    """
    where, sep, attr = text.rpartition(":")
    if not sep or not where or not attr or not all(p.isidentifier() for p in attr.split(".")):
        raise ValueError(f"{what}={text!r} is not allowed; allowed: package.module:name or path/file.py:name")
    try:
        module = _import_file(where, folder) if where.endswith(".py") else importlib.import_module(where)
    except ValueError as exc:
        raise ValueError(f"{what}={text!r}: {exc}") from None
    except Exception as exc:  # a user's module failing in any way: one line naming it
        raise ValueError(f"{what}={text!r}: {where!r} does not import ({type(exc).__name__}: {exc})") from None
    obj = module
    for part in attr.split("."):
        if not hasattr(obj, part):
            raise ValueError(f"{what}={text!r}: {where!r} has no {attr!r}; allowed: a name defined in it")
        obj = getattr(obj, part)
    return obj


def _import_file(where: str, folder: Path | None):
    """The module of a ``.py`` file, imported once under its stem (its folder joins ``sys.path`` and, for child
    processes, ``PYTHONPATH``, so that processes and pickles find it by name)."""
    path = (Path(where) if folder is None else folder / where).resolve()
    if not path.is_file():
        raise ValueError(f"{where!r} is not a file (looked for {str(path)!r}); allowed: an existing .py file")
    known = sys.modules.get(path.stem)
    origin = getattr(known, "__file__", None)
    if known is not None and origin is not None and Path(origin).resolve() == path:
        return known
    home = str(path.parent)
    if home not in sys.path:
        sys.path.insert(0, home)
    # and for the child processes that compile loops ahead (simulation.warmup): they unpickle the plant's functions
    # by module name; a child that cannot import the module rebuilds them under the name '<dynamic>', and the loop it
    # writes to the disk cache would then fail to load here
    paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if home not in paths:
        os.environ["PYTHONPATH"] = os.pathsep.join([home, *paths])
    spec = importlib.util.spec_from_file_location(path.stem, path)
    if spec is None or spec.loader is None:
        raise ValueError(f"{where!r} cannot be imported; allowed: a Python source file")
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[path.stem]
        raise
    return module


def _resolve_value(x, folder: Path, what: str):
    """A scenario file's value as an object: an import path (a string with a colon) resolved, arrays as tuples."""
    if isinstance(x, str) and ":" in x:
        return import_object(x, folder, what)
    if isinstance(x, list):
        return tuple(x)
    return x


def scenario_from_file(path, plants: dict) -> sc.Scenario:
    """The scenario a scenario file describes (:mod:`payloadctl.scenario_file`), its strings made objects here.

    Parameters
    ----------
    path : str or Path
    plants : dict
        Plant name -> class (the registry's ``PLANTS``).

    Returns
    -------
    Scenario

    Raises
    ------
    ValueError
        One line naming the file, the key and what is allowed (a law the plant contradicts: the reason).
    """
    from .. import scenario_file
    from ..laws import defaults

    doc = scenario_file.read(path)
    name, folder = Path(path).name, doc["folder"]
    table = dict(doc["plant"])
    target = table.pop("object")
    make = plants[target] if target in plants else import_object(target, folder, "plant.object")
    kwargs = {k: _resolve_value(x, folder, f"plant.{k}") for k, x in table.items()}
    try:
        plant = make(**kwargs) if callable(make) else make
    except (TypeError, ValueError) as exc:
        raise ValueError(f"{name}: [plant] {target!r}: {exc}") from None
    if not hasattr(plant, "order") or not hasattr(plant, "kind"):
        raise ValueError(f"{name}: plant.object={target!r} gives a {type(plant).__name__}; allowed: a plant")
    laws = defaults(plant)
    chosen = doc["laws"] or tuple(k for k, c in laws.items() if not isinstance(c, str))
    controllers = []
    for law in chosen:
        if law not in laws:
            raise ValueError(f"{name}: laws contains {law!r}; allowed: {', '.join(laws)}")
        if isinstance(laws[law], str):
            raise ValueError(f"{name}: laws contains {law!r}, refused for this plant: {laws[law]}")
        controllers.append((law, laws[law]))
    out = sc.Scenario(
        name=doc["name"], description=doc["description"], plant=plant, controllers=tuple(controllers),
        x0=doc.get("x0", (0.0,) * plant.order), noise_std=doc.get("noise_std", (0.0,) * plant.order),
        **{k: doc[k] for k in (*scenario_file.NUMBERS, *scenario_file.SIGNALS) if k in doc},
        ranges=doc["ranges"],
    )  # fmt: skip
    for law, values in doc["gains"].items():
        if law not in out.controller_names:
            raise ValueError(f"{name}: [gains.{law}] is not a law of the scenario; allowed: {', '.join(chosen)}")
        keys = {k.split(".", 1)[1]: kind for k, kind in settable_keys(out).items() if k.startswith(f"{law}.")}
        for field, x in values.items():
            if field not in keys:
                raise ValueError(f"{name}: gains.{law}.{field} is not known; allowed: {', '.join(keys)}")
            value = SWITCHING.get(x, x) if keys[field] == "switching" else _resolve_value(x, folder, field)
            try:
                out = apply(out, f"{law}.{field}", value)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"{name}: gains.{law}.{field}={x!r} is not allowed: {exc}") from None
    return out
