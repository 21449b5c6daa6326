"""The vectorised environment's kernels: the loop's per-sample sequence for many scenarios, actions from outside.

Each environment runs what ``run_lanes`` runs for one lane, from the engine's public pieces
(``payloadctl.simulation.engine``): the schedules advance (``advance_channels``), the measurement takes the
noise, the quantisation and the output disturbance, the prefilter gives the reference (``reference``,
``prefilter_step``), the metrics accumulate (``payloadctl.metrics``), the input is saturated and the plant is
integrated over the sample by the loop's own RK4 (``plant_kernels(plant).integrate_sample``). The kernels are
built once per plant's ``integrate_sample`` (``step_kernel``): for the built-in plants the cached one.
"""

from __future__ import annotations

import hashlib
import math
import types
from pathlib import Path

import numba
import numpy as np

from .. import metrics as mt
from .._jit import CONTRACT, python_function
from ..schedules import OUTPUT_DISTURBANCE, SETPOINT
from ..simulation import engine
from . import observation as ob

_BLOWUP = 1e9  # as the loop: a state component beyond this is treated as diverged


@numba.njit(cache=True, nogil=True, inline="always")
def _state_status(x, xlo, xhi):
    st = engine.OK
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]) or abs(x[i]) > _BLOWUP:
            st = engine.NONFINITE_STATE
        elif (x[i] <= xlo[i] or x[i] >= xhi[i]) and st == engine.OK:
            st = engine.OUT_OF_BOUNDS
    return st


def observe(e, k, grid, env, noise, xm, ref, acc):
    """Environment ``e`` at sample ``k``: schedules, measurement ``xm[e]``, reference ``ref[e]``, the metrics'
    error terms; returns OK or ``ERROR_BOUND`` (the plant's own error beyond the bound)."""
    Ts, N, substeps, pf_on, pf_omega, pf_a, pf_np, E_Ts, end_start, tol, kind = grid
    x, z, pp, xlo, xhi, ulo, uhi, sch_t, sch_v, idx, cur, nxt, noise_std, quant, max_error, ev_end, ev_ws = env
    n = x.shape[1]
    t = k * Ts
    engine.advance_channels(sch_t[e], sch_v[e], idx[e], cur[e], nxt[e], t, tol)
    for i in range(n):
        xm[e, i] = x[e, i] + noise_std[e, i] * noise[e, i]
    q = quant[e]
    if q > 0.0:
        xm[e, 0] = q * math.floor(xm[e, 0] / q + 0.5)
    xm[e, 0] += cur[e, OUTPUT_DISTURBANCE]
    r = cur[e, SETPOINT]
    if not pf_on:
        z[e, 0] = r
    engine.reference(pf_on, pf_a, z[e], r, ref[e], 0, 1, n)
    ae, aes = abs(ref[e, 0] - xm[e, 0]), abs(ref[e, 0] - x[e, 0])
    mt.add_error(acc, e, k, N, Ts, ae, aes)
    return engine.ERROR_BOUND if aes > max_error[e] else engine.OK


def advance_sample(e, k, u, at_limit, grid, env, xm, ref, acc, scratch):
    """Environment ``e`` from sample ``k`` to ``k + 1`` with the applied input ``u`` held (``at_limit``: whether
    the input sat at its limit, ``metrics.at_input_limit``); returns the state's status (OK,
    ``NONFINITE_STATE`` or ``OUT_OF_BOUNDS``)."""
    Ts, N, substeps, pf_on, pf_omega, pf_a, pf_np, E_Ts, end_start, tol, kind = grid
    x, z, pp, xlo, xhi, ulo, uhi, sch_t, sch_v, idx, cur, nxt, noise_std, quant, max_error, ev_end, ev_ws = env
    t, t1 = k * Ts, (k + 1) * Ts
    ae, aes = abs(ref[e, 0] - xm[e, 0]), abs(ref[e, 0] - x[e, 0])  # sample k's errors, before the plant moves
    integrate_sample(kind, pp[e], x[e], u, t, t1, substeps, sch_t[e], sch_v[e], idx[e], cur[e], nxt[e], tol)
    mt.add_input(acc, e, k, t, ae, aes, u, Ts, ev_end[e], ev_ws[e], end_start, tol, at_limit)
    if pf_on:
        n, C = z.shape[1], idx.shape[1]
        E, zt, zsave, sid = scratch
        engine.prefilter_step(
            pf_np, pf_omega, E_Ts, E, z[e], zt, zsave, sch_t[e : e + 1], sch_v[e : e + 1], sid,
            idx[e].reshape((C, 1)), cur[e], nxt[e].reshape((C, 1)), t, t1, tol, 1, n,
        )  # fmt: skip
    return _state_status(x[e], xlo[e], xhi[e])


def _step(a, grid, env, state, out, noise, op, error_scale, smoothness):
    """Every live environment over one decision: the action ``a[e]`` (in [-1, 1]) held for ``hold`` samples.

    ``state = (k, xm, ref, ostate, acc)``, ``out = (reward, status, done, u_applied, metrics, obs)``: the rewards
    (mean of ``1 / (1 + |e| / error_scale)`` over the samples reached, less ``smoothness`` times the change of
    the normalised applied input since the last decision), the status of an ended episode, whether it
    ended (completed at sample N or diverged), the applied input, the metrics of completed episodes, the next
    observation. ``noise`` (hold, envs, n) standard normals (zeros when noiseless).
    """
    Ts, N, substeps, pf_on, pf_omega, pf_a, pf_np, E_Ts, end_start, tol, kind = grid
    k, xm, ref, ostate, acc = state
    reward, status, done, u_applied, metrics, obs = out
    ulo, uhi = env[5], env[6]
    hold = int(op[ob.HOLD])
    n = xm.shape[1]
    scratch = (np.empty((n, n)), np.empty(n), np.empty(n), np.zeros(1, dtype=np.int64))
    for e in range(a.shape[0]):
        command = ob.action_input(op, 0, a[e], 0, 1)
        u = min(max(command, ulo[e]), uhi[e])
        at_limit = mt.at_input_limit(command, ulo[e], uhi[e])
        u_applied[e] = u
        previous = ostate[e, 2] if op[ob.HISTORY] > 0 else (u - op[ob.U_MID]) / op[ob.U_HALF]
        ob.advance(op, 0, ostate[e], 0, xm[e], ref[e], u, 0, 1)
        change = abs((u - op[ob.U_MID]) / op[ob.U_HALF] - previous)
        total, count, st, fin = 0.0, 0, engine.OK, False
        for j in range(hold):
            st = advance_sample(e, k[e], u, at_limit, grid, env, xm, ref, acc, scratch)
            k[e] += 1
            if st != engine.OK:
                break
            st = observe(e, k[e], grid, env, noise[j], xm, ref, acc)
            total += 1.0 / (1.0 + abs(ref[e, 0] - xm[e, 0]) / error_scale)
            count += 1
            if st != engine.OK:
                break
            if k[e] == N:
                mt.finish(acc, e, N, Ts, metrics[e])
                fin = True
                break
        reward[e] = total / max(count, 1) - smoothness * change
        status[e] = st
        done[e] = fin or st != engine.OK
        if st != engine.OK:
            for i in range(metrics.shape[1]):
                metrics[e, i] = np.nan
        ob.features(op, 0, ostate[e], 0, xm[e], ref[e], obs[e], 0, 0, 1)


_KERNELS: dict = {}


def _sources_digest() -> str:
    """A digest of the sources these kernels inline or call: numba checks only this file for staleness, so a
    change to the observation, the metrics or the engine's pieces must give the cached copies another name."""
    package = Path(__file__).resolve().parents[1]
    files = [
        package / "learning" / "_kernels.py", package / "learning" / "observation.py", package / "metrics.py",
        package / "_jit.py", package / "plants.py", package / "schedules.py",
        *sorted((package / "simulation").glob("*.py")),
    ]  # fmt: skip
    digest = hashlib.sha1()
    for f in files:
        digest.update(f.read_bytes())
    return digest.hexdigest()[:10]


def step_kernel(plant_kernels, builtin: bool):
    """``(observe, step)`` compiled against ``plant_kernels.integrate_sample`` (the namespace of
    ``engine.plant_kernels(plant)``): once per plant's kernels, cached on disk for the built-in plants (``builtin``),
    whose kernels are one namespace. Plain Python under ``NUMBA_DISABLE_JIT=1``."""
    key = id(plant_kernels)
    hit = _KERNELS.get(key)
    if hit is None or hit[0] is not plant_kernels:
        g = dict(globals())
        g["integrate_sample"] = plant_kernels.integrate_sample
        tag = f"builtin_{_sources_digest()}" if builtin else f"user{len(_KERNELS)}"
        for name in ("observe", "advance_sample", "_step"):
            py = python_function(globals()[name])
            fn = types.FunctionType(py.__code__, g, f"{name}__{tag}", py.__defaults__, py.__closure__)
            fn.__qualname__ = f"{py.__qualname__}__{tag}"
            # the per-sample pieces inlined into the step: no call passing (and reference counting) 17 arrays
            options = dict(cache=builtin, nogil=True, error_model="numpy", fastmath=set(CONTRACT))
            if name == "_step":
                g[name] = numba.njit(**options)(fn)  # type: ignore[call-overload]
            else:
                g[name] = numba.njit(inline="always", **options)(fn)  # type: ignore[call-overload]
        hit = _KERNELS[key] = (plant_kernels, g["observe"], g["_step"])
    return hit[1], hit[2]


integrate_sample = None
"""Bound to a plant's ``integrate_sample`` in the copies :func:`step_kernel` compiles."""
