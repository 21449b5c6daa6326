"""The batch kernel: a range of scenarios through the single-scenario kernel ``run_scenario``.

``run_batch`` runs scenarios ``lo .. hi-1`` one after the other with the GIL released; ``batch.py`` runs
disjoint ranges on a pool of threads. (A numba ``prange`` over the same call measured three times slower per
scenario than this serial loop, so the threads are Python's; the results do not depend on their number.)
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from ._loop import run_scenario


@jit
def run_batch(
    order, lo, hi,
    pkind, pp, x0, xlo, xhi, ulo, uhi,
    ckind, cp, bp, cs, work_size,
    sch_t, sch_v,
    Ts, N, substeps,
    pf_omega, pf_a, pf_np, E_Ts,
    noise_std, quant, seeds,
    max_error, ev_end, ev_ws, end_start,
    record, record_weights,
    out_x, out_yref, out_ym, out_e, out_ucmd, out_u, out_m, out_w,
    metrics, status, last,
):  # fmt: skip
    """Run scenarios ``lo <= i < hi`` with row ``i`` of every per-scenario array; ``cs`` rows end as final states."""
    work = np.zeros(work_size)
    for i in range(lo, hi):
        work[:] = 0.0
        s, kk = run_scenario(
            order,
            pkind, pp[i], x0[i], xlo, xhi, ulo, uhi,
            ckind, cp[i], bp[i], cs[i], work,
            sch_t[i], sch_v[i],
            Ts, N, substeps,
            pf_omega, pf_a, pf_np, E_Ts,
            noise_std, quant, seeds[i],
            max_error, ev_end[i], ev_ws[i], end_start,
            record, record_weights,
            out_x[i], out_yref[i], out_ym[i], out_e[i], out_ucmd[i], out_u[i], out_m[i], out_w[i],
            metrics[i],
        )  # fmt: skip
        status[i] = s
        last[i] = kk
