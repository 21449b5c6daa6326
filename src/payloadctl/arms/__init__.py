"""Serial arms of revolute joints with a payload at the tool: model, URDF reader and numba dynamics kernels.

The kernels (``arm_accel_lanes`` and friends in :mod:`payloadctl.arms._kernels`) take the lane layout of the
simulation engine; :class:`SerialArm` wraps them for one state. :data:`ARM_MODELS` maps the names of the shipped
models to their factories.
"""

from __future__ import annotations

from collections.abc import Callable
from importlib import resources

from ._kernels import arm_accel_lanes as arm_accel_lanes
from ._kernels import arm_bias_lanes as arm_bias_lanes
from ._kernels import arm_inverse_dynamics_lanes as arm_inverse_dynamics_lanes
from ._kernels import arm_mass_matrix_lanes as arm_mass_matrix_lanes
from ._kernels import scratch_size as scratch_size
from ._model import SerialArm as SerialArm
from ._rk4 import arm_rk4_lanes as arm_rk4_lanes
from ._rk4 import arm_run_lanes as arm_run_lanes
from ._rk4 import rk4_scratch_size as rk4_scratch_size
from ._rk4 import token as token
from ._urdf import read_urdf as read_urdf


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


ARM_MODELS: dict[str, Callable[..., SerialArm]] = {"planar-2link": planar_2link, "puma560": puma560}
"""Shipped arm models by name: each a factory ``f(tool_offset=(0, 0, 0)) -> SerialArm`` (offset in m)."""

# closed-loop control (after the factories above: the scenarios build their arms with them)
from .control import ArmBatchResult as ArmBatchResult  # noqa: E402
from .control import ArmController as ArmController  # noqa: E402
from .control import ArmRun as ArmRun  # noqa: E402
from .control import ArmScenario as ArmScenario  # noqa: E402
from .control import Structure as Structure  # noqa: E402
from .control import run_arm_batch as run_arm_batch  # noqa: E402
from .control import simulate_arm as simulate_arm  # noqa: E402
from .scenarios import ARM_CONTROLLERS as ARM_CONTROLLERS  # noqa: E402
from .scenarios import CASES as CASES  # noqa: E402
from .scenarios import arm_scenario as arm_scenario  # noqa: E402
from .scenarios import compare_arms as compare_arms  # noqa: E402
from .scenarios import random_arm_scenarios as random_arm_scenarios  # noqa: E402
from .tuning import ARM_SPACES as ARM_SPACES  # noqa: E402
from .tuning import ArmDesign as ArmDesign  # noqa: E402
from .tuning import ArmFamily as ArmFamily  # noqa: E402
