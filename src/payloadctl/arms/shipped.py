"""The shipped arm models: their URDF files (package data, ``models/*.urdf``) and a factory for each."""

from __future__ import annotations

from importlib import resources

from ._model import SerialArm


def model_path(name: str):
    """Path of a shipped URDF file, ``models/<name>.urdf`` inside the package.

    Parameters
    ----------
    name : str
        File name without ``.urdf``: ``planar_2link`` or ``puma560``.

    Returns
    -------
    importlib.resources.abc.Traversable
        The file (use ``importlib.resources.as_file`` for a path on disk); it may not exist for another name.
    """
    return resources.files(__package__).joinpath("models", f"{name}.urdf")


def planar_2link(tool_offset=(0.0, 0.0, 0.0)) -> SerialArm:
    """2-link planar arm in a vertical plane, 0.4 m + 0.3 m, 2.0 + 1.5 kg; payload at the tip (link "tool").

    Parameters
    ----------
    tool_offset : array_like, shape (3,)
        Position of the payload in the tool link's frame, m.

    Returns
    -------
    SerialArm
    """
    with resources.as_file(model_path("planar_2link")) as path:
        return SerialArm.from_urdf(path, tool_offset=tool_offset, tool_link="tool")


def puma560(tool_offset=(0.0, 0.0, 0.0)) -> SerialArm:
    """PUMA 560, 6 joints, Armstrong-Khatib-Burdick 1986 kinematics and inertias; payload at flange "tool0".

    Parameters
    ----------
    tool_offset : array_like, shape (3,)
        Position of the payload in the flange's frame, m.

    Returns
    -------
    SerialArm
    """
    with resources.as_file(model_path("puma560")) as path:
        return SerialArm.from_urdf(path, tool_offset=tool_offset, tool_link="tool0")
