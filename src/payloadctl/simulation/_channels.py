"""The loop's schedule channels: each lane's current piece and next switching time, advanced when one is due."""

from __future__ import annotations

import numpy as np

from .._jit import jit
from .._jit import jit_inline as _inline
from ..schedules import PAYLOAD, STATE_DISTURBANCE, TORQUE


@_inline
def _refresh(sch_t, sch_v, s, idx, cur, nxt, c, l):
    """Value ``cur[c * L + l]`` and next switching time ``nxt[c, l]`` (inf: none) of channel ``c`` of scenario ``s``."""
    j = idx[c, l]
    cur[c * idx.shape[1] + l] = sch_v[s, c, j]  # cur is flat (channel, lane)
    nxt[c, l] = sch_t[s, c, j + 1] if j + 1 < sch_t.shape[2] else np.inf


@_inline
def _advance(sch_t, sch_v, s, idx, cur, nxt, c, l, t, tol):
    """Move lane ``l``'s channel ``c`` (schedules of scenario ``s``) to the piece holding at time ``t``."""
    L = sch_t.shape[2]
    while idx[c, l] + 1 < L and sch_t[s, c, idx[c, l] + 1] <= t + tol:
        idx[c, l] += 1
    _refresh(sch_t, sch_v, s, idx, cur, nxt, c, l)


@jit
def _advance_all(sch_t, sch_v, s, idx, cur, nxt, l, t, tol):
    """Move every channel of lane ``l`` to the piece holding at ``t``; returns the earliest pending switch."""
    t_any = np.inf
    for c in range(sch_t.shape[1]):
        _advance(sch_t, sch_v, s, idx, cur, nxt, c, l, t, tol)
        t_any = min(t_any, nxt[c, l])
    return t_any


_PLANT_CHANNELS = (PAYLOAD, STATE_DISTURBANCE, TORQUE)  # the channels that act on the plant, in this order


@_inline
def _next_plant_switch(nxt, l):
    """Earliest pending switch of the channels that act on the plant (payload, state disturbance, torque)."""
    return min(nxt[PAYLOAD, l], min(nxt[STATE_DISTURBANCE, l], nxt[TORQUE, l]))


@jit
def advance_channels(sch_t, sch_v, idx, cur, nxt, t, tol):
    """Move every channel of one scenario's schedules (channels, pieces) to the piece holding at ``t`` (s)."""
    C = sch_t.shape[0]
    ti, tv = sch_t.reshape((1, C, sch_t.shape[1])), sch_v.reshape((1, C, sch_v.shape[1]))
    ix, nx = idx.reshape((C, 1)), nxt.reshape((C, 1))
    for c in range(C):
        _advance(ti, tv, 0, ix, cur, nx, c, 0, t, tol)
