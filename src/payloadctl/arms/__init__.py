"""Serial arms of revolute joints with a payload at the tool: model, URDF reader and numba dynamics kernels.

The kernels (``arm_accel_lanes`` and friends in :mod:`payloadctl.arms._kernels`) take the lane layout of the
simulation engine; :class:`SerialArm` wraps them for one state. :data:`ARM_MODELS` maps the names of the shipped
models to their factories.
"""

from __future__ import annotations

from collections.abc import Callable

from ._attach import Payload as Payload
from ._kernels import arm_accel_lanes as arm_accel_lanes
from ._kernels import arm_bias_lanes as arm_bias_lanes
from ._kernels import arm_inverse_dynamics_lanes as arm_inverse_dynamics_lanes
from ._kernels import arm_mass_matrix_lanes as arm_mass_matrix_lanes
from ._kernels import scratch_size as scratch_size
from ._model import SerialArm as SerialArm
from ._model import read_urdf as read_urdf
from ._rk4 import arm_rk4_lanes as arm_rk4_lanes
from ._rk4 import arm_run_lanes as arm_run_lanes
from ._rk4 import rk4_scratch_size as rk4_scratch_size
from ._rk4 import token as token
from .control import ArmBatchResult as ArmBatchResult
from .control import ArmController as ArmController
from .control import ArmRun as ArmRun
from .control import ArmScenario as ArmScenario
from .control import Structure as Structure
from .control import run_arm_batch as run_arm_batch
from .control import simulate_arm as simulate_arm
from .design import ArmDesign as ArmDesign
from .design import design_for_arm as design_for_arm
from .scenarios import ARM_CONTROLLERS as ARM_CONTROLLERS
from .scenarios import CASES as CASES
from .scenarios import ArmCase as ArmCase
from .scenarios import arm_case as arm_case
from .scenarios import arm_controller as arm_controller
from .scenarios import arm_scenario as arm_scenario
from .scenarios import compare_arms as compare_arms
from .scenarios import random_arm_scenarios as random_arm_scenarios
from .shipped import model_path as model_path
from .shipped import planar_2link as planar_2link
from .shipped import puma560 as puma560
from .tuning import ARM_SPACES as ARM_SPACES
from .tuning import ArmFamily as ArmFamily

ARM_MODELS: dict[str, Callable[..., SerialArm]] = {"planar-2link": planar_2link, "puma560": puma560}
"""Shipped arm models by name: each a factory ``f(tool_offset=(0, 0, 0)) -> SerialArm`` (offset in m)."""
