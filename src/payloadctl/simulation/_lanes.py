"""The loop's lane arrays: borrowed without reference counting, on the kernel's stack, counts fixed at compile time.

Every lane array of ``_loop.run_lanes`` is flat, component ``i`` of lane ``l`` at ``i * L + l``; the tokens
``order_token`` and ``lanes_token`` make ``n`` and ``L`` part of the compiled type. :func:`_load_group` loads the
scenarios of one group of lanes; :func:`_park` and :func:`_unpark` move a run that goes on from its lane to a row
of its own and back, so that the runs left can be regrouped into fewer lanes (see ``_loop.run_lanes``).
"""

from __future__ import annotations

import numpy as np
from numba.core import cgutils, types
from numba.extending import intrinsic, lower_builtin, overload, type_callable
from numba.np.arrayobj import populate_array

from .._jit import jit_inline as _inline
from .._jit import jit_loop_leaf as _loop_leaf
from ._channels import _advance_all


def _borrow(a):
    """The array ``a`` without its reference count (identity in Python).

    numba counts references to every array a variable holds, with an atomic operation each time an array is passed
    to an inlined helper; on the per-sample path that costs more than the arithmetic. A borrowed array has no
    meminfo, so those operations vanish. It is valid while ``a`` is alive: arguments are (the caller holds them),
    arrays allocated in the kernel are kept alive to its end by :func:`_keep`.
    """
    return a


@intrinsic
def _borrow_intrinsic(typingctx, a):
    if not isinstance(a, types.Array):
        return None

    def codegen(context, builder, signature, args):
        src = context.make_array(a)(context, builder, value=args[0])
        out = context.make_array(a)(context, builder)
        out.meminfo = cgutils.get_null_value(out.meminfo.type)
        out.parent = cgutils.get_null_value(out.parent.type)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(out, name, getattr(src, name))
        return out._getvalue()

    return a(a), codegen


# an overload (a function numba compiles once per array type), not lowered at the call site as _stack is: lowered
# there, the sliding-mode batch of 400 runs took 0.64-0.69 s in place of 0.55-0.56 s (measured, same bits)
@overload(_borrow, jit_options={"cache": True})  # type: ignore[typeddict-unknown-key]
def _borrow_overload(a):
    return lambda a: _borrow_intrinsic(a)


def _stack(rows, lanes):
    """A float array of ``len(rows) * len(lanes)`` entries on the stack of the compiled kernel (uninitialised).

    ``rows`` and ``lanes`` are tuples (tokens), so the size is a compile-time constant. LLVM knows that such an
    array overlaps no other, and keeps it in registers where every index is a constant (one lane): a single run's
    RK4 step then passes no value through memory (half the time of heap scratch, measured). Plain numpy in Python.
    """
    return np.empty(len(rows) * len(lanes))


@type_callable(_stack)
def _stack_type(context):
    def typer(rows, lanes):
        if isinstance(rows, types.BaseTuple) and isinstance(lanes, types.BaseTuple):
            return types.Array(types.float64, 1, "C")
        return None

    return typer


@lower_builtin(_stack, types.BaseTuple, types.BaseTuple)
def _stack_lower(context, builder, signature, args):
    # lowered at the call site (not an overload, which numba compiles as a function of its own): the alloca is in
    # the calling kernel's frame. In a function of its own the array would point into that function's frame, gone
    # once it returns; LLVM's inlining at the default optimisation level hid that (NUMBA_OPT=0 read garbage, tested)
    rows, lanes = signature.args
    size = len(rows) * len(lanes)
    intp = context.get_value_type(types.intp)
    data = cgutils.alloca_once(builder, context.get_value_type(types.float64), size=max(size, 1))
    out = context.make_array(signature.return_type)(context, builder)
    populate_array(out, data=data, shape=[intp(size)], strides=[intp(8)], itemsize=intp(8), meminfo=None)
    return out._getvalue()


_int = np.int64
"""An integer argument of a helper the loop calls without inlining (``_retire``, ``_fill_unreached``), as a plain
int64: numba would compile one version of the helper per constant it is called with (the lane count, a status)."""


@_inline
def _keep(owners):
    """Use ``owners`` here, so that the arrays borrowed from them stay allocated up to this point."""
    return len(owners)


def order_token(n: int) -> tuple:
    """The ``order`` argument of :func:`run_lanes` for a plant of order ``n``: a tuple of ``n`` zeros."""
    return (0.0,) * int(n)


def lanes_token(lanes: int) -> tuple:
    """The ``lanes`` argument of :func:`run_lanes`: a tuple of ``lanes`` zeros (the count is compiled in)."""
    return (0.0,) * int(lanes)


@_inline
def _copy_row(table, row, s, l, L):
    """Row ``s`` of a per-scenario ``table`` into lane ``l`` of ``L`` of its lane array ``row``."""
    for i in range(table.shape[1]):
        row[i * L + l] = table[s, i]


@_loop_leaf
def _load_group(group, shape, lane_ids, tables, rows, states, settings, settings_lanes, cleared, schedule):
    """Load scenarios ``pending[g0 .. g0 + used - 1]`` into the lanes (every per-lane array of :func:`run_lanes`),
    each at the start of its run.

    The arguments are the loop's arrays in groups (tuples): ``group = (pending, g0, used)``; ``shape = (lanes,
    order)``, the tokens; ``lane_ids = (sid, live)``, each lane's scenario and whether it is one of the group's;
    ``tables = (pp, cp, bp, cs, mp)``, the per-scenario rows of plant, controller, block parameters, controller
    state and model plant, and ``rows`` their lane arrays; ``states = (x0, x, z)``: the initial states, the lanes'
    states and prefilter states; ``settings = (xlo, xhi, noise_std, ulo, uhi, quant, max_error)`` per scenario and
    ``settings_lanes`` their lane arrays; ``cleared = (work, acc, uu)``: the law's scratch, the metric
    accumulators and the input held, set to zero; ``schedule = (sch_t, sch_v, idx, cur, nxt, t_any, tol)``: the
    schedules' switching times and values, each lane's position, current values, next switching times and
    earliest pending switch, and the time tolerance (s).

    A leaf (compiled once for every law's loop, inlined by LLVM): it runs once per group of lanes, so it costs no
    run time. The per-sample pieces of the loop stay inlined by numba: as leaves of their own (tried, the same
    bits) the SMC batch ran about 40 % and a single SMC run about 14 % slower (measured in interleaved rounds; the
    commit history gives the figures)."""
    pending, g0, used = group
    lanes, order = shape
    sid, live = lane_ids
    pp, cp, bp, cs, mp = tables
    ppl, cpl, bpl, csl, mpl = rows
    x0, x, z = states
    xlo, xhi, noise_std, ulo, uhi, quant, max_error = settings
    xlol, xhil, noisel, ulol, uhil, quantl, maxel = settings_lanes
    work, acc, uu = cleared
    sch_t, sch_v, idx, cur, nxt, t_any, tol = schedule
    n, L = len(order), len(lanes)
    for l in range(L):
        # lanes past the last scenario repeat it, and are never written back
        s = pending[g0 + min(l, used - 1)]
        sid[l] = s
        live[l] = l < used
        _copy_row(pp, ppl, s, l, L)
        _copy_row(cp, cpl, s, l, L)
        _copy_row(bp, bpl, s, l, L)
        _copy_row(cs, csl, s, l, L)
        for i in range(work.shape[0] // L):
            work[i * L + l] = 0.0
        _copy_row(mp, mpl, s, l, L)
        for i in range(n):
            x[i * L + l] = x0[s, i]
            z[i * L + l] = x0[s, i]  # prefilter state starts at x(0)
            xlol[i * L + l] = xlo[s, i]
            xhil[i * L + l] = xhi[s, i]
            noisel[i * L + l] = noise_std[s, i]
        ulol[l], uhil[l], quantl[l], maxel[l] = ulo[s], uhi[s], quant[s], max_error[s]
        for i in range(acc.shape[0]):
            acc[i, l] = 0.0
        for c in range(idx.shape[0]):
            idx[c, l] = 0
        t_any[l] = _advance_all(sch_t, sch_v, s, idx, cur, nxt, l, 0.0, tol)  # earliest pending switch
        uu[l] = 0.0


REGROUPINGS = 16
"""How often a batch's runs are regrouped: at every ``ceil(N / REGROUPINGS)`` samples, the runs that go on are
parked, and lanes whose runs have ended (diverged) take runs parked by the other groups of the same call. A lane
so idles for at most that many samples (one sixteenth of a run) instead of to the end of its group."""


@_inline
def park_width(n: int, Ns: int, accumulators: int, channels: int) -> int:
    """The floats :func:`_park` keeps of one run: its state and prefilter state (``n`` each), controller state
    (``Ns``), metric accumulators, schedule channels' values and next switching times (``channels`` each) and the
    earliest pending switch. The input held is not kept: every sample sets it before reading it, and no run is
    parked at its last sample, which reads the previous one."""
    return 2 * n + Ns + accumulators + 2 * channels + 1


@_loop_leaf
def _park(r, l, L, n, x, z, csl, acc, cur, nxt, idx, t_any, parked, parked_idx):
    """Keep what lane ``l`` of ``L`` carries from one sample to the next in row ``r`` of ``parked`` (floats, see
    :func:`park_width`) and ``parked_idx`` (schedule positions). What the loop recomputes at every sample (the
    measured state, the reference, the model rows, the law's scratch) is not kept."""
    j = 0
    for i in range(n):
        parked[r, j] = x[i * L + l]
        parked[r, j + 1] = z[i * L + l]
        j += 2
    for i in range(csl.shape[0] // L):
        parked[r, j] = csl[i * L + l]
        j += 1
    for i in range(acc.shape[0]):
        parked[r, j] = acc[i, l]
        j += 1
    for c in range(idx.shape[0]):
        parked[r, j] = cur[c * L + l]
        parked[r, j + 1] = nxt[c, l]
        parked_idx[r, c] = idx[c, l]
        j += 2
    parked[r, j] = t_any[l]


@_loop_leaf
def _unpark(r, l, L, n, x, z, csl, acc, cur, nxt, idx, t_any, parked, parked_idx):
    """Put the run kept in row ``r`` by :func:`_park` back into lane ``l`` of ``L`` (loaded by :func:`_load_group`
    first, which sets what the run does not carry: parameters, limits, the law's scratch)."""
    j = 0
    for i in range(n):
        x[i * L + l] = parked[r, j]
        z[i * L + l] = parked[r, j + 1]
        j += 2
    for i in range(csl.shape[0] // L):
        csl[i * L + l] = parked[r, j]
        j += 1
    for i in range(acc.shape[0]):
        acc[i, l] = parked[r, j]
        j += 1
    for c in range(idx.shape[0]):
        cur[c * L + l] = parked[r, j]
        nxt[c, l] = parked[r, j + 1]
        idx[c, l] = parked_idx[r, c]
        j += 2
    t_any[l] = parked[r, j]
