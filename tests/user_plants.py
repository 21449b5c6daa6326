"""The user plant the tests share: the Delft arm's macro joint, eq. (2), written as an :class:`InputAffinePlant`.

A user plant's loop is compiled once per plant functions and control law, and cached on disk under the functions'
fingerprint (``simulation/_kernels.py``). Tests that only need *a* user plant use this one: a worker compiles its
sliding-mode loop once, or loads it when the other worker has written it already. (An xdist group that forces
them into one worker was tried: ``--dist loadgroup`` reordered the suite so that both workers compiled the same
loops at the same time, 29 s of duplicated compilation against 5 s, and the suite was no faster.)
"""

from __future__ import annotations

import math

import numba

import payloadctl as pc


@numba.njit
def arm_f(x, m):
    """f of eq. (2) with the nominal arm's parameters, rad/s^2: (g / L) sin(phi)."""
    return (9.81 / 0.4) * math.sin(x[0])


@numba.njit
def arm_g(x, m):
    """g of eq. (2) with the nominal arm's parameters, rad/s^2 per m of input: -(K r / (L^2 m)) sin(phi)."""
    return -(568.0 * 0.075 / (0.4 * 0.4 * m)) * math.sin(x[0])


USER_ARM = pc.InputAffinePlant(
    order=2, f_function=arm_f, g_function=arm_g, input_min=0.02, input_max=0.2, lower=(0.0, -50.0),
    upper=(math.pi, 50.0), default_payload=0.35,
)  # fmt: skip
"""The nominal :class:`~payloadctl.DelftArm` (K = 568 N/m, L = 0.4 m, r = 0.075 m, g = 9.81 m/s^2) by hand."""
