"""The one integration loop: sampled controller with zero-order hold, RK4 plant, in-kernel metrics.

``run_lanes`` is the one kernel: ``simulate`` runs it with one lane, a batch with ``lanes`` scenarios side by
side in every thread, in lock-step (structure of arrays: every state, parameter and signal is a flat array,
component ``i`` of lane ``l`` at ``i * L + l``). The steps that are the same for every lane (RK4 through the
plant, the fuzzy memberships, the adaptation) are loops over lanes that LLVM vectorises; events that differ
between lanes (a switch inside a sample, a run that ends) are handled lane by lane with the same helpers. A lane
whose run has ended goes on computing unused values until the next regrouping (see ``run_lanes``). Functions
that call the plant (``_PLANT_DEPENDENT``) are rebuilt with user plant functions for
:class:`~payloadctl.plants.InputAffinePlant` (same code objects, other globals); see ``_kernels.py``. The loop's
pieces live in modules of their own: ``_integration`` (the plant's RK4 over lanes, which calls the plant: its copies
for a user plant take this module's globals), ``_lanes`` (the lane arrays), ``_channels`` (the schedules),
``_prefilter`` (the reference) and ``_outcome`` (how a run ends).

Speed: every helper on the per-sample path (plant, controller, fuzzy basis, schedule, metrics) is inlined into
``run_lanes`` (by numba, ``inline="always"``; the fuzzy basis and the plant's integration ``_integrate``, which
do not depend on the law and so are compiled once for every law's loop, by LLVM: ``_jit.jit_leaf``,
``_jit.jit_loop_leaf``) and works on whole arrays with indices, never on array views, so the loop does no
reference counting and no allocation.
``run_lanes`` uses numba's ``error_model="numpy"``: a division by zero gives inf/NaN (flagged as a diverged
run) instead of raising.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .. import metrics as mt
from .._jit import jit_inline as _inline
from .._jit import jit_loop as _jit_loop
from .._jit import jit_loop_leaf as _loop_leaf
from .._jit import python_function
from ..plants import ARM, GENERIC, SERVO, TORQUE_LIMIT, plant_fg
from ..schedules import CHANNELS, OUTPUT_DISTURBANCE, PAYLOAD, SETPOINT
from ..schedules import STATE_DISTURBANCE as STATE_DISTURBANCE  # read by _integration's copies (user plants)
from ..schedules import TORQUE as TORQUE

# the loop's pieces, in modules of their own; imported under their names, so that the loop (and its copies bound to
# a user plant, which take this module's globals: _kernels._rebind) and the other kernels find them here
from ._blocks import actuate as _actuate
from ._blocks import any_on as _blocks_on
from ._blocks import sense as _sense
from ._blocks import state_rows as _block_rows
from ._channels import _PLANT_CHANNELS as _PLANT_CHANNELS
from ._channels import _advance as _advance
from ._channels import _advance_all as _advance_all
from ._channels import _next_plant_switch as _next_plant_switch
from ._channels import advance_channels as advance_channels
from ._integration import _ONE_INPUT as _ONE_INPUT
from ._integration import _integrate as _integrate
from ._integration import _integrate_lane as _integrate_lane
from ._integration import _rk4 as _rk4
from ._integration import _rk4_step as _rk4_step
from ._integration import integrate_sample as integrate_sample
from ._lanes import REGROUPINGS as REGROUPINGS
from ._lanes import _borrow as _borrow
from ._lanes import _int as _int
from ._lanes import _keep as _keep
from ._lanes import _load_group as _load_group
from ._lanes import _park as _park
from ._lanes import _stack as _stack
from ._lanes import _unpark as _unpark
from ._lanes import lanes_token as lanes_token
from ._lanes import order_token as order_token
from ._lanes import park_width as park_width
from ._outcome import ERROR_BOUND as ERROR_BOUND
from ._outcome import NONFINITE_INPUT as NONFINITE_INPUT
from ._outcome import NONFINITE_STATE as NONFINITE_STATE
from ._outcome import OK as OK
from ._outcome import OUT_OF_BOUNDS as OUT_OF_BOUNDS
from ._outcome import _fill_unreached as _fill_unreached
from ._outcome import _retire as _retire
from ._outcome import _state_status as _state_status
from ._prefilter import _prefilter_apply as _prefilter_apply
from ._prefilter import _prefilter_step as _prefilter_step
from ._prefilter import _prefilter_transition as _prefilter_transition
from ._prefilter import _reference as _reference

# a controller's nominal model of a built-in kind always runs the built-in kernel, also in a loop rebound to a
# user plant's functions (where ``plant_fg`` is the user's); see setup._check_nominal_model
_builtin_plant_fg = plant_fg

# the metric accumulators of ``metrics.py``, same code, inlined into the loop
_add_error = numba.njit(nogil=True, inline="always")(python_function(mt.add_error))
_add_input = numba.njit(nogil=True, inline="always")(python_function(mt.add_input))


# tokens of _stack: one row of lane values per schedule channel, and per row of the law's model (f, g, df/dm, dg/dm)
_CHANNEL_ROWS = (0.0,) * len(CHANNELS)
_MODEL_ROWS = (0.0,) * 4

law = None
"""The control law's module (``command``, ``update``, ``model_payload``, ``SCRATCH_ROWS``): ``run_lanes`` is
compiled against each law's module in turn (``_kernels.kernels_for``), never against this placeholder."""

_SENSITIVITY = True
"""Whether the law reads the model's df/dm, dg/dm rows (``MODEL_SENSITIVITY`` of its module, default False):
rebound with ``law`` for each law's loop."""
_USES_MODEL = True
"""Whether the law can have a model plant (``USES_MODEL`` of its module, default True), rebound with ``law``: a
constant False lets numba prune the model rows from the loop before it inlines them (measured in BENCHMARKS.md,
"16 December 2026, 16:00-19:00 UTC": the AFC's loop compiled in 7.5 in place of 12.3 s)."""
_INPUTS = (0.0,)
"""The law's inputs token, one entry per plant input it commands (``INPUTS`` of its module, default 1), rebound
with ``law``: the input arrays hold one row of lanes per input (the second: the micro-actuator torque of a
two-input plant, clipped to +- the plant's parameter row ``TORQUE_LIMIT``)."""
_SECOND_INPUT = False
"""Whether the law commands a second input (``len(_INPUTS) > 1``), rebound with ``law``: a constant False lets
numba prune the second input's code from a single-input law's loop before it types it, as ``_USES_MODEL``."""


@_jit_loop
def run_lanes(order, lanes, lo, hi, plant, controller, signals, grid, outputs):
    """Run scenarios ``lo <= s < hi``, ``len(lanes)`` at a time side by side, each ``N`` samples of ``Ts`` s.

    The arguments come in one tuple per concern, each packed in one place (``setup.pack_*``):

    - ``plant = (kind, pp, x0, xlo, xhi, ulo, uhi)``: the plant kind (an integer), parameters, initial states, the
      admissible state box (S, n) and the actuator limits (S,), every one per scenario;
    - ``controller = (cp, bp, cs, work_size, model_kind, mp)``: the law's parameters, basis, states (in: initial,
      out: final), scratch rows, and its model plant's kind (-1: none) and parameters;
    - ``signals = (sch_t, sch_v, noise_std, quant, seeds, blocks)``: packed schedules, sensor noise (S, n) and
      encoder quantisation (S,) per scenario, the noise seeds, and the actuator and sensor blocks (S, W) of
      ``actuation.pack_blocks``;
    - ``grid = (Ts, N, substeps, pf_omega, pf_a, pf_np, E_Ts, max_error, ev_end, ev_ws, end_start)``: sampling,
      prefilter (shared by the scenarios of one call), error bound (S,) and metric windows;
    - ``outputs = (record, record_weights, out_x, out_yref, out_ym, out_e, out_ucmd, out_u, out_m, out_w,
      metrics, status, last)``.

    ``order`` and ``lanes`` are tuples of zeros (``order_token(n)``, ``lanes_token(L)``): their lengths, the plant
    order and the number of lanes, are part of the compiled type. So every loop over state components unrolls and
    every loop over lanes has a fixed length: the RK4 step is a straight loop over lanes, which LLVM vectorises.
    The plant kind is a value: one compiled loop runs every built-in plant (its branch on the kind is the same in
    every lane; measured in BENCHMARKS.md, "Cold start", as fast as a loop compiled per kind). The control law is
    the module ``law`` this function is compiled against (see ``_kernels.kernels_for``). Row ``s`` of every
    per-scenario array belongs to scenario ``s``. ``cs[s]`` ends as the final controller state; ``metrics[s]``
    receives the metrics of ``metrics.NAMES`` (NaN when the run diverged), ``status[s]`` why it ended and
    ``last[s]`` the sample where it did. Sensor noise needs one lane (numpy's generator is one stream, seeded at
    the start of each run).

    With several lanes the runs are regrouped every ``ceil(N / REGROUPINGS)`` samples: the runs that go on are
    parked, and the next round of groups takes them in order, so that lanes whose runs have ended (diverged) are
    filled again and a round needs fewer groups. Each run still computes exactly its own numbers (its lane and
    its neighbours do not enter them). Returns the loop's iterations, one per group and sample.
    """
    kind, pp, x0, xlo, xhi, ulo, uhi = plant
    cp, bp, cs, work_size, model_kind, mp = controller
    sch_t, sch_v, noise_std, quant, seeds, blocks = signals
    Ts, N, substeps, pf_omega, pf_a, pf_np, E_Ts, max_error, ev_end, ev_ws, end_start = grid
    record, record_weights, out_x, out_yref, out_ym, out_e, out_ucmd, out_u, out_m, out_w, metrics, status, last = (
        outputs
    )
    # no reference counting on the per-sample path (see _borrow); arguments are held by the caller
    pp, x0, xlo, xhi, cp, bp, cs, mp = (
        _borrow(pp),
        _borrow(x0),
        _borrow(xlo),
        _borrow(xhi),
        _borrow(cp),
        _borrow(bp),
        _borrow(cs),
        _borrow(mp),
    )
    sch_t, sch_v, pf_a, pf_np, E_Ts = _borrow(sch_t), _borrow(sch_v), _borrow(pf_a), _borrow(pf_np), _borrow(E_Ts)
    noise_std, seeds, ev_end, ev_ws = _borrow(noise_std), _borrow(seeds), _borrow(ev_end), _borrow(ev_ws)
    blocks = _borrow(blocks)
    ulo, uhi, quant, max_error = _borrow(ulo), _borrow(uhi), _borrow(quant), _borrow(max_error)
    out_x, out_yref, out_ym, out_e = _borrow(out_x), _borrow(out_yref), _borrow(out_ym), _borrow(out_e)
    out_ucmd, out_u, out_m, out_w = _borrow(out_ucmd), _borrow(out_u), _borrow(out_m), _borrow(out_w)
    metrics, status, last = _borrow(metrics), _borrow(status), _borrow(last)
    outs = (out_x, out_yref, out_ym, out_e, out_ucmd, out_u, out_m, out_w)
    n = len(order)  # compile-time constants (see order_token, lanes_token)
    L = len(lanes)
    Ns = cs.shape[1]
    tol = 1e-9 * Ts
    uses_model = model_kind >= 0  # the same in every scenario of a call
    Pm = mp.shape[1]
    # lane arrays: flat, component i of lane l at i * L + l (see _rk4). Those of a compile-time size are on the
    # stack (see _stack); the others, and the schedule positions and next switching times, which no vectorised
    # loop writes, are allocations of their own
    row = (0.0,)
    x, z, zt, xm = _stack(order, lanes), _stack(order, lanes), _stack(order, lanes), _stack(order, lanes)
    xs, k1, k2, xsave = _stack(order, lanes), _stack(order, lanes), _stack(order, lanes), _stack(order, lanes)
    ref, sums, cur = _stack(order + row, lanes), _stack(law.SCRATCH_ROWS, lanes), _stack(_CHANNEL_ROWS, lanes)
    model = _stack(_MODEL_ROWS, lanes)
    # per-lane scalars: applied and commanded input, |e| and e of the measured output, |e| of the state, step
    # size, earliest switch; per-lane settings: actuator limits, quantisation, error bound; state box, noise
    uu, ucmd, ael, el = _stack(_INPUTS, lanes), _stack(_INPUTS, lanes), _stack(row, lanes), _stack(row, lanes)
    ua = _stack(_INPUTS, lanes)  # the input the plant receives: uu, or the actuator's output (second input: uu's)
    aes, hh, t_any = _stack(row, lanes), _stack(row, lanes), _stack(row, lanes)
    ulol, uhil, quantl, maxel = _stack(row, lanes), _stack(row, lanes), _stack(row, lanes), _stack(row, lanes)
    xlol, xhil, noisel = _stack(order, lanes), _stack(order, lanes), _stack(order, lanes)
    C = len(_CHANNEL_ROWS)
    if sch_t.shape[1] != C:  # cur holds C rows of lanes (schedules.pack writes every channel)
        raise ValueError("sch_t must have one row per channel of schedules.CHANNELS")
    pp_own, cp_own, bp_own = np.empty(pp.shape[1] * L), np.empty(cp.shape[1] * L), np.empty(bp.shape[1] * L)
    cs_own, work_own, mp_own = np.empty(max(Ns, 1) * L), np.empty(work_size * L), np.empty(max(Pm, 1) * L)
    nxt_own, idx_own = np.empty((C, L)), np.zeros((C, L), dtype=np.int64)
    acc_own = mt.accumulator(L)
    sid_own, live_own, split_own = np.zeros(L, dtype=np.int64), np.zeros(L, dtype=np.bool_), np.zeros(L, dtype=np.bool_)
    E_own = np.empty((n, n))
    blocked = _blocks_on(blocks, lo, hi)  # actuator or sensor blocks in some run of this call
    bst_own = np.zeros(_block_rows(n) * L if blocked else 1)
    ppl, cpl, bpl = _borrow(pp_own), _borrow(cp_own), _borrow(bp_own)
    csl, work, mpl = _borrow(cs_own), _borrow(work_own), _borrow(mp_own)
    nxt, idx, acc = _borrow(nxt_own), _borrow(idx_own), _borrow(acc_own)
    sid, live, split, E = _borrow(sid_own), _borrow(live_own), _borrow(split_own), _borrow(E_own)
    bst = _borrow(bst_own)
    for j in range(len(_MODEL_ROWS) * L):
        model[j] = 0.0  # stays zero for a law without a model
    pf_on = pf_omega > 0.0
    noisy = False  # the noise generator is one stream: a call with noise runs one lane (batch.py)
    for s in range(lo, hi):
        for i in range(n):
            if noise_std[s, i] > 0.0:
                noisy = True
    if L > 1 and noisy:  # its lanes would share one generator stream, and regrouping would reorder it
        raise ValueError("noise_std > 0 is not allowed with more than one lane; allowed: one lane (lanes_token(1))")
    # the runs still to run from sample k_begin on, in order (all of lo .. hi - 1 at first). With several lanes,
    # every ``span`` samples the runs that go on are parked (_park) and regrouped, so a lane whose run has ended
    # takes another run within at most ``span`` samples; one lane never regroups (a single run's loop is unchanged)
    pending_own = np.arange(lo, hi)
    # runs with blocks are not regrouped (their lanes' block states are not parked): span past the end
    span = N + 1 if (L == 1 or blocked) else max(1, -(-N // REGROUPINGS))
    kept = 0 if L == 1 else hi - lo
    parked_own = np.empty((kept, park_width(n, max(Ns, 1), acc_own.shape[0], C)))
    parked_idx_own = np.empty((kept, C), dtype=np.int64)
    pending, parked, parked_idx = _borrow(pending_own), _borrow(parked_own), _borrow(parked_idx_own)
    # one loop over the groups of every round (the rounds are not a loop of their own: one lane then keeps the loop
    # nest of a plain loop over groups); m_next counts the runs parked at k_stop, written over pending's front
    m, m_next, g0, k_begin, steps = hi - lo, 0, 0, 0, 0
    k_stop = min(N, span)
    while g0 < m:
        used = min(L, m - g0)
        _load_group(
            (pending, _int(g0), used),
            (lanes, order),
            (sid, live),
            (pp, cp, bp, cs, mp),
            (ppl, cpl, bpl, csl, mpl),
            (x0, x, z),
            (xlo, xhi, noise_std, ulo, uhi, quant, max_error),
            (xlol, xhil, noisel, ulol, uhil, quantl, maxel),
            (work, acc, uu),
            (sch_t, sch_v, idx, cur, nxt, t_any, tol),
        )
        if L > 1 and k_begin > 0:  # L a compile-time constant: numba prunes this for one lane
            for l in range(L):
                _unpark(
                    sid[l] - lo, l, _int(L), _int(n), x, z, csl, acc, cur, nxt, idx, t_any, parked, parked_idx
                )  # fmt: skip
        if noisy:
            np.random.seed(seeds[sid[0]])
        k = k_begin
        while True:
            steps += 1
            t = k * Ts
            for l in range(L):
                if t_any[l] <= t + tol:  # a switch is due: advance every channel of this lane
                    t_any[l] = _advance_all(sch_t, sch_v, sid[l], idx, cur, nxt, l, t, tol)
            # measurement: sensor noise, encoder quantisation of x1, disturbance added to the measured output
            for j in range(n * L):
                xm[j] = x[j]
            if noisy:
                for l in range(L):
                    for i in range(n):
                        if noisel[i * L + l] > 0.0:
                            xm[i * L + l] += np.random.normal(0.0, noisel[i * L + l])
            for l in range(L):
                q = quantl[l]
                if q > 0.0:
                    xm[l] = q * math.floor(xm[l] / q + 0.5)
                xm[l] += cur[OUTPUT_DISTURBANCE * L + l]
            if blocked:  # the sensor's filtered velocity and delay (every run of a call with blocks starts at 0)
                for l in range(L):
                    _sense(blocks, sid[l], bst, xm, k, Ts, l, L, n)
            for l in range(L):
                r = cur[SETPOINT * L + l]
                if not pf_on:
                    z[l] = r
                _reference(pf_on, pf_a, z, r, ref, l, L, n)
                el[l] = ref[l] - xm[l]  # the paper's tracking error, e = y_r - y of the measured output y
                ael[l] = abs(el[l])
                aes[l] = abs(ref[l] - x[l])  # the error of the plant's own output x1
                _add_error(acc, l, k, N, Ts, ael[l], aes[l])
            if record:
                for l in range(L):
                    if live[l]:
                        s = sid[l]
                        for i in range(n):
                            out_x[s, k, i] = x[i * L + l]
                        out_yref[s, k] = ref[l]
                        out_e[s, k] = el[l]
                        out_ym[s, k] = xm[l]
                        out_m[s, k] = cur[PAYLOAD * L + l]
                        if record_weights:
                            for i in range(Ns):
                                out_w[s, k, i] = csl[i * L + l]
            for l in range(L):
                # the error bound watches the plant's own error (a measurement pulse does not end a run), at every
                # sample, the last one included
                if live[l] and aes[l] > maxel[l]:
                    live[l] = False
                    _retire(
                        sid[l], l, _int(L), _int(ERROR_BOUND), _int(k), csl, cs, metrics, status, last, record,
                        record_weights, outs,
                    )  # fmt: skip
            if k == N:
                if record:
                    for l in range(L):
                        if live[l]:
                            s = sid[l]
                            out_ucmd[s, k] = out_ucmd[s, k - 1] if k > 0 else 0.0
                            out_u[s, k] = ua[l]
                break
            if _USES_MODEL:  # a constant: pruned, with what it would inline, for a law without a model plant
                if uses_model:
                    _model(model_kind, lanes, mpl, csl, cpl, cur, xm, model)
            law.command(cpl, bpl, csl, work, sums, xm, ref, model, ucmd, L, n)
            for l in range(L):
                if live[l] and not math.isfinite(ucmd[l]):
                    live[l] = False
                    _retire(
                        sid[l], l, _int(L), _int(NONFINITE_INPUT), _int(k), csl, cs, metrics, status, last, record,
                        record_weights, outs,
                    )  # fmt: skip
            if _SECOND_INPUT:  # a constant (pruned for one input): the torque, limited by the plant's TORQUE_LIMIT row
                for l in range(L):
                    if live[l] and not math.isfinite(ucmd[L + l]):
                        live[l] = False
                        _retire(
                            sid[l], l, _int(L), _int(NONFINITE_INPUT), _int(k), csl, cs, metrics, status, last,
                            record, record_weights, outs,
                        )  # fmt: skip
                for l in range(L):
                    tl = ppl[TORQUE_LIMIT * L + l]
                    uu[L + l] = min(max(ucmd[L + l], -tl), tl)
                    ua[L + l] = uu[L + l]
            for l in range(L):
                uu[l] = min(max(ucmd[l], ulol[l]), uhil[l])  # the actuator limit, applied here only
            if blocked:
                for l in range(L):
                    ua[l] = _actuate(blocks, sid[l], bst, uu[l], k, Ts, ulol[l], uhil[l], l, L)
            else:
                for l in range(L):
                    ua[l] = uu[l]
            # plant over [t_k, t_k+1] first: the adaptation below does not touch the plant, and issued after the
            # plant step it no longer stands between the input and the RK4 chain in the processor's window
            t1 = (k + 1) * Ts
            _integrate(
                kind, order, lanes, _INPUTS, ppl, x, ua, t, t1, substeps, sch_t, sch_v, sid, idx, cur, nxt, tol, xs,
                k1, k2, hh, xsave, split,
            )  # fmt: skip
            law.update(cpl, csl, work, sums, xm, ref, model, uu, Ts, L, n)
            for l in range(L):
                s = sid[l]
                # the sample is at the limit where the law's command reached or passed a bound (either input's)
                lim = mt.at_input_limit(ucmd[l], ulol[l], uhil[l])
                if _SECOND_INPUT:
                    tl = ppl[TORQUE_LIMIT * L + l]
                    lim = lim or mt.at_input_limit(ucmd[L + l], -tl, tl)
                _add_input(acc, l, k, t, ael[l], aes[l], ua[l], Ts, ev_end[s], ev_ws[s], end_start, tol, lim)
            if record:
                for l in range(L):
                    if live[l]:
                        s = sid[l]
                        out_ucmd[s, k] = ucmd[l]
                        out_u[s, k] = ua[l]
            # prefilter over [t_k, t_k+1]
            if pf_on:
                _prefilter_step(
                    pf_np, pf_omega, E_Ts, E, z, zt, xsave, sch_t, sch_v, sid, idx, cur, nxt, t, t1, tol, L, n
                )
            k += 1
            any_live = False
            for l in range(L):
                if live[l]:
                    st = _state_status(x, xlol, xhil, l, L, n)
                    if st != OK:
                        live[l] = False
                        s = sid[l]
                        if record:
                            for i in range(n):
                                out_x[s, k, i] = x[i * L + l]
                        _retire(
                            s, l, _int(L), _int(st), _int(k), csl, cs, metrics, status, last, record, record_weights,
                            outs,
                        )  # fmt: skip
                    any_live = any_live or live[l]
            if not any_live:
                break
            if L > 1 and k == k_stop and k < N:  # a regrouping (pruned for one lane): the runs that go on wait
                for l in range(L):
                    if live[l]:
                        live[l] = False
                        pending[m_next] = sid[l]
                        m_next += 1
                        _park(
                            sid[l] - lo, l, _int(L), _int(n), x, z, csl, acc, cur, nxt, idx, t_any, parked,
                            parked_idx,
                        )  # fmt: skip
                break
        for l in range(L):
            if live[l]:  # completed
                s = sid[l]
                mt.finish(acc, l, N, Ts, metrics[s])
                for i in range(Ns):
                    cs[s, i] = csl[i * L + l]
                status[s] = OK
                last[s] = k
                _fill_unreached(record, record_weights, _int(OK), _int(k), s, *outs)
        g0 += L
        if L > 1 and g0 >= m:  # the round's last group: the parked runs start the next round at k_stop
            m, m_next, g0, k_begin = m_next, 0, 0, k_stop
            k_stop = min(N, k_begin + span)
    _keep((pp_own, cp_own, bp_own, cs_own, work_own, mp_own, nxt_own, idx_own, acc_own))
    _keep((sid_own, live_own, split_own, E_own, pending_own, parked_own, parked_idx_own, bst_own))
    return steps


@_loop_leaf
def _model(model_kind, lanes, mpl, csl, cpl, cur, xm, model):
    """The law's model rows for every lane: f, g, df/dm, dg/dm of its model plant at the measured state ``xm``
    and the payload the law asks for (``law.model_payload``); df/dm, dg/dm by a forward difference, only for a law
    that reads them (``_SENSITIVITY``: its module's ``MODEL_SENSITIVITY``, bound per law by ``_kernels``; the
    rows stay zero otherwise).

    One loop over the lanes per plant kind, each with its kind a constant: LLVM then drops the other kinds'
    arithmetic from the loop. With the kind a value inside one loop, the vectorised loop computed every kind's
    branch in every lane (divisions included) and kept the one it needed (measured in BENCHMARKS.md)."""
    L = len(lanes)  # a compile-time constant (see lanes_token)
    if model_kind == GENERIC:  # the simulated user plant's own f and g
        _model_lanes(GENERIC, mpl, csl, cpl, cur, xm, model, L)
    elif model_kind == SERVO:
        _model_lanes(SERVO, mpl, csl, cpl, cur, xm, model, L)
    else:  # the arm (ARM and ARM_FULL have the same f and g)
        _model_lanes(ARM, mpl, csl, cpl, cur, xm, model, L)


@_inline
def _model_lanes(kind, mpl, csl, cpl, cur, xm, model, L):
    """:func:`_model` for a model plant of the kind ``kind`` (a constant where it is called)."""
    for l in range(L):
        m = law.model_payload(cpl, csl, cur[PAYLOAD * L + l], l, L)
        if kind == GENERIC:
            f, g = plant_fg(kind, mpl, xm, l, L, m)
        else:
            f, g = _builtin_plant_fg(kind, mpl, xm, l, L, m)
        model[l] = f
        model[L + l] = g
        if _SENSITIVITY:
            dm = 1e-6 * max(m, 1e-3)  # controllers._base.model_step
            if kind == GENERIC:
                f2, g2 = plant_fg(kind, mpl, xm, l, L, m + dm)
            else:
                f2, g2 = _builtin_plant_fg(kind, mpl, xm, l, L, m + dm)
            model[2 * L + l] = (f2 - f) / dm
            model[3 * L + l] = (g2 - g) / dm


_PLANT_DEPENDENT = (
    "_rk4",
    "_rk4_step",
    "_integrate_lane",
    "_integrate",
    "integrate_sample",
    "_model_lanes",
    "_model",
    "run_lanes",
)
_LAW_DEPENDENT = ("_model_lanes", "_model", "run_lanes")
