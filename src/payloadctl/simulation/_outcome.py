"""How a run in a lane ends: the status codes, the admissible-set check, and what a lane writes when it is retired."""

from __future__ import annotations

import math

import numpy as np

from .._jit import jit
from .._jit import jit_inline as _inline

OK = 0
NONFINITE_STATE = 1
OUT_OF_BOUNDS = 2
ERROR_BOUND = 3
NONFINITE_INPUT = 4

_BLOWUP = 1e9  # a state component beyond this is treated as diverged


@_inline
def _state_status(x, xlo, xhi, l, L, n):
    """OK, or why lane ``l``'s state (flat ``x``) has left the admissible set (flat bounds ``xlo``, ``xhi``).

    A non-finite (or blown-up) component is reported as such whatever the other components are: it wins over a
    component that is merely out of bounds.
    """
    st = OK
    for i in range(n):
        xi = x[i * L + l]
        if not math.isfinite(xi) or abs(xi) > _BLOWUP:
            st = NONFINITE_STATE
        elif (xi <= xlo[i * L + l] or xi >= xhi[i * L + l]) and st == OK:
            st = OUT_OF_BOUNDS
    return st


@jit
def _fill_unreached(record, record_weights, st, k, s, out_x, out_yref, out_ym, out_e, out_ucmd, out_u, out_m, out_w):
    """NaN where the run of scenario ``s``, ended at sample ``k`` with status ``st``, did not reach."""
    if not record:
        return
    first_sample = k if st == NONFINITE_STATE or st == OUT_OF_BOUNDS else k + 1  # y_r, measured y, e, m, weights
    first_input = k + 1 if st == OK else k  # commanded and applied u
    out_x[s, k + 1 :, :] = np.nan
    for out in (out_yref, out_ym, out_e, out_m):
        out[s, first_sample:] = np.nan
    if record_weights:
        out_w[s, first_sample:, :] = np.nan
    for out in (out_ucmd, out_u):
        out[s, first_input:] = np.nan


@jit
def _retire(s, l, L, st, k, csl, cs, metrics, status, last, record, record_weights, outs):
    """Scenario ``s`` in lane ``l`` of ``L`` diverged at sample ``k`` with status ``st``: write its outcome (NaN
    metrics, final controller state) and NaN where its recorded signals ``outs`` were not reached."""
    for i in range(cs.shape[1]):
        cs[s, i] = csl[i * L + l]
    for i in range(metrics.shape[1]):
        metrics[s, i] = np.nan
    status[s] = st
    last[s] = k
    _fill_unreached(record, record_weights, st, k, s, *outs)
