"""An arm scenario of one's own in TOML: a URDF, its tool link and a pick-and-place cycle (SI units).

:func:`payloadctl.arms.scenarios.arm_case` makes such a file an :class:`~payloadctl.arms.scenarios.ArmCase`, which
``simulate``, ``montecarlo``, ``compare`` and ``tune`` take as ``--scenario path/file.toml`` (the file's ``[arm]``
table tells it from a one-joint scenario file)::

    name = "ur5_pick_place"          # default: the file's stem
    [arm]
    urdf = "ur5_robot.urdf"          # relative to this file
    tool_link = "tool0"              # where the load hangs (default: the chain's last link)
    tool_offset = [0.0, 0.0, 0.0]    # m, in the tool link's frame

    [cycle]
    home = [0.0, -1.2, 1.2, 0.0, 0.5, 0.0]    # rad, one per joint; pick and place likewise
    pick = [0.6, -1.0, 1.4, -0.3, 0.6, 0.2]
    place = [-0.6, -1.4, 1.0, 0.3, 0.4, -0.2]
    times = [0.5, 2.0, 2.5, 4.5, 5.0]          # s: move to pick, attach, move to place, release, return
    duration = 7.0                             # s
    mass = 2.0                                 # kg, the nominal cycle's load
    mass_range = [0.0, 5.0]                    # kg, Monte Carlo
    pose_spread = 0.2                          # rad, Monte Carlo spread of the pick and place poses
    nominal_payload = 1.0                      # kg, the model-based laws' fixed payload
    # bandwidth = 10.0                         # rad/s; default: payloadctl.arms.design_for_arm
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from ._model import SerialArm
from .design import design_for_arm

_CYCLE = ("home", "pick", "place", "times", "duration", "mass", "mass_range", "pose_spread", "nominal_payload")


def is_arm_file(name) -> bool:
    """Whether ``name`` is a ``.toml`` file with an ``[arm]`` table (an arm scenario file)."""
    path = Path(str(name))
    if path.suffix != ".toml" or not path.is_file():
        return False
    try:
        return isinstance(tomllib.loads(path.read_text(encoding="utf-8")).get("arm"), dict)
    except (OSError, tomllib.TOMLDecodeError, UnicodeDecodeError):
        return False


def _numbers(where: str, x, count: int | None = None) -> tuple:
    ok = isinstance(x, list) and x and all(isinstance(y, int | float) and not isinstance(y, bool) for y in x)
    if not ok or not all(math.isfinite(y) for y in x) or (count is not None and len(x) != count):
        size = f"{count} " if count is not None else ""
        raise ValueError(f"{where}={x!r} is not allowed; allowed: an array of {size}finite numbers")
    return tuple(float(y) for y in x)


def _number(where: str, x) -> float:
    if not isinstance(x, int | float) or isinstance(x, bool) or not math.isfinite(x):
        raise ValueError(f"{where}={x!r} is not allowed; allowed: a finite number")
    return float(x)


def read(path) -> dict:
    """The checked settings of the arm scenario file at ``path``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    dict
        ``name``, ``urdf`` (a resolved Path), ``tool_link`` (str or None), ``tool_offset`` (3 floats, m) and the
        cycle's fields (poses in rad, times in s, masses in kg; ``bandwidth`` in rad/s or None).

    Raises
    ------
    ValueError
        One line naming the file, the key, the value and what is allowed.
    """
    p = Path(path)
    try:
        doc = tomllib.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"arm scenario file {str(p)!r} does not exist; allowed: a readable .toml file") from None
    except tomllib.TOMLDecodeError as exc:
        raise ValueError(f"arm scenario file {str(p)!r} is not valid TOML: {exc}") from None
    unknown = sorted(set(doc) - {"name", "arm", "cycle"})
    if unknown:
        raise ValueError(f"{p.name}: key {unknown[0]!r} is not known; allowed: name, [arm], [cycle]")
    arm, cycle = doc.get("arm"), doc.get("cycle")
    if not isinstance(arm, dict) or not isinstance(arm.get("urdf"), str):
        raise ValueError(f"{p.name}: [arm] needs urdf = a file name; allowed: urdf, tool_link, tool_offset")
    bad = sorted(set(arm) - {"urdf", "tool_link", "tool_offset"})
    if bad:
        raise ValueError(f"{p.name}: arm.{bad[0]} is not known; allowed: urdf, tool_link, tool_offset")
    urdf = (p.parent / arm["urdf"]).resolve()
    if not urdf.is_file():
        raise ValueError(f"{p.name}: arm.urdf={arm['urdf']!r} is not a file (looked for {str(urdf)!r})")
    if not isinstance(cycle, dict):
        raise ValueError(f"{p.name}: no [cycle] table; allowed: [cycle] with {', '.join(_CYCLE)}")
    missing = [k for k in _CYCLE if k not in cycle]
    extra = sorted(set(cycle) - {*_CYCLE, "bandwidth"})
    if missing or extra:
        what = f"needs cycle.{missing[0]}" if missing else f"has cycle.{extra[0]}, not known"
        raise ValueError(f"{p.name}: {what}; allowed: {', '.join(_CYCLE)}, bandwidth")
    out = {
        "name": doc.get("name", p.stem),
        "urdf": urdf,
        "tool_link": arm.get("tool_link"),
        "tool_offset": _numbers(f"{p.name}: arm.tool_offset", arm.get("tool_offset", [0.0, 0.0, 0.0]), 3),
    }
    n = len(_numbers(f"{p.name}: cycle.home", cycle["home"]))
    for k in ("home", "pick", "place"):
        out[k] = _numbers(f"{p.name}: cycle.{k}", cycle[k], n)
    out["times"] = _numbers(f"{p.name}: cycle.times", cycle["times"], 5)
    out["mass_range"] = _numbers(f"{p.name}: cycle.mass_range", cycle["mass_range"], 2)
    for k in ("duration", "mass", "pose_spread", "nominal_payload"):
        out[k] = _number(f"{p.name}: cycle.{k}", cycle[k])
    out["bandwidth"] = _number(f"{p.name}: cycle.bandwidth", cycle["bandwidth"]) if "bandwidth" in cycle else None
    return out


def case_fields(path) -> dict:
    """The keyword arguments of :class:`~payloadctl.arms.scenarios.ArmCase` for the file at ``path``: its arm from
    the URDF, its cycle, and the design from the arm (:func:`~payloadctl.arms.design_for_arm`) unless the file
    gives a ``bandwidth``.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    dict
    """
    doc = read(path)
    urdf, tool = str(doc["urdf"]), doc["tool_link"]

    def factory(tool_offset=doc["tool_offset"]) -> SerialArm:
        return SerialArm.from_urdf(urdf, tool_offset=tool_offset, tool_link=tool)

    arm = factory()
    if len(doc["home"]) != arm.dof:
        raise ValueError(f"{Path(path).name}: cycle.home has {len(doc['home'])} angles; allowed: {arm.dof}")
    design = None if doc["bandwidth"] is not None else design_for_arm(arm, doc["home"], doc["mass_range"])
    keep = ("name", "home", "pick", "place", "pose_spread", "mass", "mass_range", "nominal_payload", "times")
    return {
        **{k: doc[k] for k in keep}, "arm_factory": factory, "duration": doc["duration"], "design": design,
        "bandwidth": doc["bandwidth"] if design is None else design.bandwidth,
    }  # fmt: skip
