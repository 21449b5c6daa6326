"""The actuator and sensor blocks of :mod:`payloadctl.actuation`, one sample of one lane, inlined into the loop."""

from __future__ import annotations

import math

from .._jit import jit_inline
from ..actuation import (
    AMAX,
    DELAY,
    DRIVE,
    DRIVE_SUBSTEPS,
    LAG_A,
    LAG_C,
    MAX_DELAY_SAMPLES,
    ON,
    QUANTUM,
    SENSOR_DELAY,
    SLEW,
    VEL_A,
    VMAX,
    WN,
    ZETA,
)

RING = MAX_DELAY_SAMPLES + 1
"""Slots of a delay line: the newest value and :data:`MAX_DELAY_SAMPLES` older ones."""

_RATE, _Y, _YD, _PREV, _VF, _LINE = 0, 1, 2, 3, 4, 5  # rows of a lane's block state: rate limiter, lag or drive
# (y, y'), filtered difference (previous position, filtered velocity), then the actuator's delay line and one
# sensor delay line per state component


@jit_inline
def state_rows(order):
    """Rows of one lane's block state for a plant of ``order``."""
    return _LINE + RING * (1 + order)


@jit_inline
def any_on(blocks, lo, hi):
    """Whether any scenario ``lo <= s < hi`` has an actuator or sensor block."""
    on = False
    for s in range(lo, hi):
        if blocks[s, ON] > 0.0:
            on = True
    return on


@jit_inline
def sense(blocks, s, st, xm, k, Ts, l, L, n):
    """Lane ``l``'s measured state ``xm`` at sample ``k`` of scenario ``s`` through its sensor (in place)."""
    a = blocks[s, VEL_A]
    if a >= 0.0 and n >= 2:  # velocity by a filtered difference of the measured position
        p = xm[l]
        if k == 0:
            st[_PREV * L + l] = p
            st[_VF * L + l] = xm[L + l]
        else:
            raw = (p - st[_PREV * L + l]) / Ts
            st[_VF * L + l] = a * st[_VF * L + l] + (1.0 - a) * raw
            st[_PREV * L + l] = p
        xm[L + l] = st[_VF * L + l]
    d = int(blocks[s, SENSOR_DELAY])
    if d > 0:
        for i in range(n):
            base = (_LINE + RING * (1 + i)) * L + l
            if k == 0:
                for j in range(RING):
                    st[base + j * L] = xm[i * L + l]
            st[base + (k % RING) * L] = xm[i * L + l]
            xm[i * L + l] = st[base + ((k - d) % RING) * L]


@jit_inline
def actuate(blocks, s, st, u, k, Ts, ulo, uhi, l, L):
    """The actuator's output over sample ``k`` of scenario ``s`` in lane ``l`` for the law's saturated command
    ``u``, clipped to ``[ulo, uhi]`` (state in ``st``)."""
    q = blocks[s, QUANTUM]
    if q > 0.0:
        u = q * math.floor(u / q + 0.5)
    if k == 0:  # a run starts with the actuator settled at the first command
        for j in range(RING):
            st[(_LINE + j) * L + l] = u
        st[_RATE * L + l] = u
        st[_Y * L + l] = u
        st[_YD * L + l] = 0.0
    d = int(blocks[s, DELAY])
    if d > 0:
        st[(_LINE + k % RING) * L + l] = u
        u = st[(_LINE + (k - d) % RING) * L + l]
    r = blocks[s, SLEW]  # r Ts, the largest step per sample
    if r < math.inf:
        v0 = st[_RATE * L + l]
        u = v0 + min(max(u - v0, -r), r)
        st[_RATE * L + l] = u
    a = blocks[s, LAG_A]
    if a >= 0.0:  # first-order lag, exact for u held over the sample; the plant sees its mean
        y = st[_Y * L + l]
        out = u + (y - u) * blocks[s, LAG_C]
        st[_Y * L + l] = a * y + (1.0 - a) * u
    elif blocks[s, DRIVE] > 0.0:  # position loop with speed and acceleration limits; the plant sees its mean
        wn, zeta, vmax, amax = blocks[s, WN], blocks[s, ZETA], blocks[s, VMAX], blocks[s, AMAX]
        h = Ts / DRIVE_SUBSTEPS
        y, yd, total = st[_Y * L + l], st[_YD * L + l], 0.0
        for _ in range(DRIVE_SUBSTEPS):
            acc = min(max(wn * wn * (u - y) - 2.0 * zeta * wn * yd, -amax), amax)
            yd = min(max(yd + h * acc, -vmax), vmax)
            y += h * yd
            total += y
        st[_Y * L + l], st[_YD * L + l] = y, yd
        out = total / DRIVE_SUBSTEPS
    else:
        out = u
    return min(max(out, ulo), uhi)
