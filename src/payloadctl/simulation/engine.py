"""The engine's pieces that every loop of the package is built from, by public names.

The one-joint loop (``run_lanes``) and the arm loop (``payloadctl.arms``) run the same per-sample sequence: the
schedules advance, the prefilter gives the reference, the law commands, the input is saturated, the plant is
integrated, the law updates, the metrics accumulate, the status is checked and a finished run retires. The pieces
of that sequence that do not depend on the plant's dynamics are defined once, here and in the modules behind these
names; the arm loop, the real-time stepper and the interop adapters call them through this module. The arm loop is
compiled without fast-math flags (it calls exact copies, ``payloadctl._exact``); the one-joint loop contracts
multiply-adds, which keeps Tables I and III bitwise as published.

Kernels (numba, called from other kernels or from Python with arrays as documented in their own docstrings):

- :data:`advance_channels`, :data:`advance_all`, :data:`advance_channel`: the schedules' piecewise-constant
  channels (payload kg, set-point rad, disturbances) at a time t (s);
- :data:`prefilter_transition`, :data:`prefilter_apply`, :data:`prefilter_step`, :data:`reference`: the
  critically damped set-point prefilter ``(s + omega)^n`` (omega rad/s), exact over a sample;
- :data:`add_error`, :data:`add_input`: the in-kernel metrics' accumulation (rad, and the input's unit);
- :data:`stack`, :data:`count`: lane-major scratch arrays and counts read from float vectors;
- :data:`actuate`, :data:`block_state_rows`: one sample of the actuator block of ``payloadctl.actuation`` in one
  lane (the input's unit), and the rows of a lane's block state.

Status codes of a run (``Status`` names them): :data:`OK`, :data:`NONFINITE_STATE`, :data:`NONFINITE_INPUT`,
:data:`OUT_OF_BOUNDS`, :data:`ERROR_BOUND`.
"""

from __future__ import annotations

from ._blocks import actuate as actuate
from ._blocks import state_rows as block_state_rows
from ._callees import _A1 as ARRAY_1D
from ._callees import _A2 as ARRAY_2D
from ._callees import _A3 as ARRAY_3D
from ._callees import _BOOL1 as BOOL_1D
from ._callees import _F8 as FLOAT
from ._callees import _I1 as INT_1D
from ._callees import _I2 as INT_2D
from ._callees import _I8 as INT
from ._callees import _leaf as is_leaf
from ._callees import engine_common as engine_common
from ._channels import _advance as advance_channel
from ._channels import _advance_all as advance_all
from ._channels import advance_channels as advance_channels
from ._kernels import _law_tag as law_tag
from ._kernels import plant_kernels as plant_kernels
from ._lanes import _int as count
from ._lanes import _stack as stack
from ._loop import _add_error as add_error
from ._loop import _add_input as add_input
from ._outcome import ERROR_BOUND as ERROR_BOUND
from ._outcome import NONFINITE_INPUT as NONFINITE_INPUT
from ._outcome import NONFINITE_STATE as NONFINITE_STATE
from ._outcome import OK as OK
from ._outcome import OUT_OF_BOUNDS as OUT_OF_BOUNDS
from ._prefilter import _prefilter_apply as prefilter_apply
from ._prefilter import _prefilter_step as prefilter_step
from ._prefilter import _prefilter_transition as prefilter_transition
from ._prefilter import _reference as reference
from .setup import _prefilter as prefilter_matrices_sampled

__all__ = [
    "ARRAY_1D",
    "ARRAY_2D",
    "ARRAY_3D",
    "BOOL_1D",
    "ERROR_BOUND",
    "FLOAT",
    "INT",
    "INT_1D",
    "INT_2D",
    "NONFINITE_INPUT",
    "NONFINITE_STATE",
    "OK",
    "OUT_OF_BOUNDS",
    "actuate",
    "add_error",
    "add_input",
    "advance_all",
    "advance_channel",
    "advance_channels",
    "block_state_rows",
    "count",
    "engine_common",
    "is_leaf",
    "law_tag",
    "plant_kernels",
    "prefilter_apply",
    "prefilter_matrices_sampled",
    "prefilter_step",
    "prefilter_transition",
    "reference",
    "stack",
]
