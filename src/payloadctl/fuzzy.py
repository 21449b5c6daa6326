"""Gaussian fuzzy basis functions phi(x) (Wang's fuzzy basis functions), eq. (6) of Beyhan et al. (2011).

Membership ``mu_i(x_j) = exp(-((x_j - c_i)/sigma_i)^2 / 2)`` on chosen state components; several components
combine by the product t-norm on the full grid of rules. ``phi_i = mu_i / sum(mu)`` when normalised (default).

The kernel is on the controller's hot path. With evenly spaced centres and one width per component (the paper's
case) the memberships of one input follow from two exponentials and a recurrence over the rules
(``_recurrence_start``), computed for many scenarios side by side by vectorised loops (``basis_lanes``); a state
so far from the centres that the recurrence would leave the range of doubles takes one branch-free exponential
per membership, relative to the nearest centre (``even_membership``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np

from ._elementary import exp
from ._jit import MAX_ROWS, jit, jit_leaf, row_count

# header of the kernel parameter vector, then one block per input component
_HEADER = 3  # normalised, number of inputs, number of rules
_BLOCK = 9  # component, count, even, c0, h, sigma, 1/h, a = 1/(2 sigma^2), gamma = exp(-2 a h^2)


@jit_leaf
def _even_params(bp, base, xj, l, L):
    """``(k, d_k, c0, h, a)`` of an evenly spaced component (block at ``base``) at ``xj`` in lane ``l``: the nearest
    centre ``k``, ``d_k = xj - c_k``, the first centre, the spacing and ``a = 1 / (2 sigma^2)``."""
    count, c0, h = bp[(base + 1) * L + l], bp[(base + 3) * L + l], bp[(base + 4) * L + l]
    inv_h, a = bp[(base + 6) * L + l], bp[(base + 7) * L + l]
    k = min(max(np.floor((xj - c0) * inv_h + 0.5), 0.0), count - 1.0)
    return k, xj - (c0 + k * h), c0, h, a


@jit_leaf
def _even_arg(xj, c0, h, a, k, d_k, normalised, i):
    """Exponent of membership ``i`` from the values of :func:`_even_params` (see :func:`even_membership`)."""
    d_i = xj - (c0 + i * h)
    return -a * (((k - i) * h) * (d_i + d_k)) if normalised else -a * (d_i * d_i)


@jit_leaf
def _even_value(xj, c0, h, a, k, d_k, normalised, i):
    """Membership ``i`` from the values of :func:`_even_params` (see :func:`even_membership`)."""
    return exp(_even_arg(xj, c0, h, a, k, d_k, normalised, i))


@jit_leaf
def single_even(bp, L):
    """Whether the basis (the same layout in all ``L`` lanes) has one input component, evenly spaced."""
    return int(bp[L]) == 1 and bp[(_HEADER + 2) * L] == 1.0


@jit_leaf
def divisor(total, normalised):
    """What the activations are divided by, from their sum ``total``: the sum (1 when it is 0, or not normalised)."""
    return (total if total > 0.0 else 1.0) if normalised else 1.0


@jit_leaf
def even_membership(bp, base, xj, l, L, normalised, i):
    """Membership ``i`` of an evenly spaced component (block at ``base``) at ``xj``, in lane ``l`` of ``L``.

    ``mu_i = exp(-(xj - c_i)^2 / (2 sigma^2))``; when ``normalised`` it is divided by the nearest membership
    ``mu_k`` (which is then exactly 1), as ``exp(-(d_i^2 - d_k^2) / (2 sigma^2))`` with
    ``d_i^2 - d_k^2 = (c_k - c_i)(d_i + d_k)``: scale-free, so no membership underflows relative to the others
    however far ``xj`` is from the centres. One branch-free ``exp`` per membership: a loop over lanes vectorises.
    """
    k, d_k, c0, h, a = _even_params(bp, base, xj, l, L)
    return _even_value(xj, c0, h, a, k, d_k, normalised, i)


@jit_leaf
def _memberships(bp, base, xj, l, L, normalised, mu, offset):
    """Memberships of one input component (value ``xj``) into rows ``offset .. offset+count`` of lane ``l``."""
    count = row_count(bp[(base + 1) * L + l])
    if bp[(base + 2) * L + l] == 1.0:  # evenly spaced centres, one width
        for i in range(count):
            mu[(offset + i) * L + l] = even_membership(bp, base, xj, l, L, normalised, i)
    else:
        start = base + _BLOCK
        for i in range(count):
            c = bp[(start + i) * L + l]
            s = bp[(start + count + i) * L + l]
            mu[(offset + i) * L + l] = exp(-0.5 * ((xj - c) / s) ** 2)
    return count


@jit_leaf
def _pair_sum(a, off, count, l, L):
    """Sum of rows ``off .. off+count`` of lane ``l``: even and odd rows in two chains (half the latency)."""
    s0 = 0.0
    s1 = 0.0
    for q in range(count // 2):
        s0 += a[(off + 2 * q) * L + l]
        s1 += a[(off + 2 * q + 1) * L + l]
    if count % 2 == 1:
        s0 += a[(off + count - 1) * L + l]
    return s0 + s1


@jit_leaf
def basis_raw_into(bp, x, l, L, mu, mu_off, phi, phi_off):
    """Unnormalised rule activations of lane ``l`` of ``L`` into rows ``phi_off ..`` of ``phi``; returns their
    :func:`divisor` (phi = activations / divisor).

    Every array is flat, entry ``j`` of lane ``l`` at ``[j * L + l]`` (with one lane: plain vectors): the basis
    ``bp``, the state ``x``, the scratch ``mu`` and ``phi``. The controller divides its weighted sums by the
    divisor, not every phi, so the division is off the path from the state to the input.
    """
    normalised = bp[l] == 1.0
    n_inputs = row_count(bp[L + l])
    rules = row_count(bp[2 * L + l])
    # block positions and row offsets as int64 values, never literals (a loop-carried literal start makes numba
    # compile a callee twice): one compiled _memberships, _even_params for every call (the commit history gives the
    # measurement)
    base = np.int64(_HEADER)
    if n_inputs == 1:
        _memberships(bp, base, x[row_count(bp[base * L + l]) * L + l], l, L, normalised, phi, np.int64(phi_off))
    else:
        offset = mu_off
        for _ in range(n_inputs):
            count = _memberships(bp, base, x[row_count(bp[base * L + l]) * L + l], l, L, normalised, mu, offset)
            offset += count
            base += _BLOCK + (0 if bp[(base + 2) * L + l] == 1.0 else 2 * count)
        for r in range(rules):  # product t-norm over the grid, first component fastest
            rem = r
            val = 1.0
            base = np.int64(_HEADER)
            offset = mu_off
            for _ in range(n_inputs):
                count = row_count(bp[(base + 1) * L + l])
                val *= mu[(offset + rem % count) * L + l]
                rem //= count
                offset += count
                base += _BLOCK + (0 if bp[(base + 2) * L + l] == 1.0 else 2 * count)
            phi[(phi_off + r) * L + l] = val
    return divisor(_pair_sum(phi, phi_off, rules, l, L) if normalised else 1.0, normalised)


@jit_leaf
def _recurrence_start(bp, xj, l, L, normalised):
    """Lane ``l``'s start of the two-exponential recurrence over the rules of an evenly spaced component.

    With ``arg_i`` the exponent of membership ``i`` (:func:`_even_arg`), ``arg_(i+1) - arg_i =
    2 a h d_i - a h^2`` for ``d_i = xj - c_i``: so ``mu_(i+1) = mu_i rho_i`` and ``rho_(i+1) = rho_i gamma`` with
    ``mu_0 = exp(arg_0)``, ``rho_0 = exp(2 a h d_0 - a h^2)`` and ``gamma = exp(-2 a h^2)`` (in the block). Returns
    ``(mu_0, rho_0, gamma, lowest)``, ``lowest`` the smaller exponent of the first and the last membership: no
    value on the way under- or overflows when it is above -700 (the exponents are a concave function of ``i``).
    """
    k, d_k, c0, h, a = _even_params(bp, np.int64(_HEADER), xj, l, L)
    arg_0 = _even_arg(xj, c0, h, a, k, d_k, normalised, 0.0)
    arg_last = _even_arg(xj, c0, h, a, k, d_k, normalised, bp[(_HEADER + 1) * L + l] - 1.0)
    d_0 = xj - c0
    return exp(arg_0), exp(2.0 * a * h * d_0 - a * h * h), bp[(_HEADER + 8) * L + l], min(arg_0, arg_last)


@jit_leaf
def basis_lanes(bp, x, L, mu, mu_off, phi, phi_off, scratch):
    """:func:`basis_raw_into` for all ``L`` lanes, without the normalising sums (the caller forms them).

    The structure of the basis (inputs, counts, spacing) is the same in every lane. For one evenly spaced input
    component (the paper's basis) the memberships follow from two exponentials per lane and a recurrence over the
    rules (:func:`_recurrence_start`), loops over lanes that LLVM vectorises; ``scratch`` holds 4 rows of ``L``
    (best an array no other overlaps). A lane whose state lies so far from the centres that the recurrence would
    leave the range of doubles takes one ``exp`` per membership instead: each lane's memberships are its own,
    whatever the other lanes hold (a lane of a batch gives the numbers of a single run).
    """
    if single_even(bp, L):
        normalised = bp[0] == 1.0
        # bounded counts, so that LLVM drops numba's negative-index wraparound and sees consecutive lanes
        rules = row_count(bp[2 * L])
        comp = row_count(bp[_HEADER * L])
        for l in range(L):
            m0, rho0, gamma, lowest = _recurrence_start(bp, x[comp * L + l], l, L, normalised)
            scratch[l], scratch[L + l], scratch[2 * L + l], scratch[3 * L + l] = m0, rho0, gamma, lowest
        for r in range(rules):
            for l in range(L):
                m, rho = scratch[l], scratch[L + l]
                phi[(phi_off + r) * L + l] = m
                scratch[l] = m * rho
                scratch[L + l] = rho * scratch[2 * L + l]
        for l in range(L):
            if not scratch[3 * L + l] > -700.0:  # this lane's recurrence left the range of doubles (or x is NaN)
                for r in range(rules):
                    mu_r = even_membership(bp, np.int64(_HEADER), x[comp * L + l], l, L, normalised, r)
                    phi[(phi_off + r) * L + l] = mu_r
        return
    for l in range(L):
        basis_raw_into(bp, x, l, L, mu, mu_off, phi, phi_off)


def _blocks(bp) -> list[tuple[int, int, float]]:
    """``(component, count, even)`` of each input component's block of the basis parameters ``bp``."""
    out, base = [], _HEADER
    for _ in range(int(bp[1])):
        count, even = int(bp[base + 1]), float(bp[base + 2])
        out.append((int(bp[base]), count, even))
        base += _BLOCK + (0 if even == 1.0 else 2 * count)
    return out


def basis_structure(bp) -> tuple:
    """What every lane of one batch must share: inputs, rules, normalisation and each block's layout."""
    return (float(bp[0]), float(bp[1]), float(bp[2]), *(float(v) for block in _blocks(bp) for v in block))


@jit
def _basis_rows(bp, states, mu, out):
    """``out[j] = phi(states[j])``: ``bp`` the basis parameters, ``states`` (M, n), ``out`` (M, rules)."""
    xc = np.empty(states.shape[1])
    # the argument types of the one-lane loop's call (lane and offset of mu int64, phi from row 1): numba compiles
    # basis_raw_into and its callees once for both, not once more for constants 0
    phi = np.empty(out.shape[1] + 1)
    zero = np.int64(0)
    for j in range(states.shape[0]):
        for i in range(states.shape[1]):
            xc[i] = states[j, i]
        total = basis_raw_into(bp, xc, zero, 1, mu, zero, phi, 1)
        for r in range(out.shape[1]):
            out[j, r] = phi[1 + r] / total


def basis_table(bp, states) -> np.ndarray:
    """phi at each row of ``states`` (shape (M, n), state units): shape (M, rules), for the basis ``bp``."""
    bp = np.ascontiguousarray(bp, dtype=float)
    states = np.ascontiguousarray(states, dtype=float)
    out = np.empty((states.shape[0], int(bp[2])))
    scratch = np.empty(max(sum(count for _, count, _ in _blocks(bp)), 1))  # every component's memberships
    _basis_rows(bp, states, scratch, out)
    return out


def _even(c: np.ndarray, w: np.ndarray) -> bool:
    if c.size < 2:
        return True
    dc = np.diff(c)
    return bool(np.all(dc > 0) and np.ptp(dc) <= 1e-12 * abs(dc[0]) and np.ptp(w) <= 1e-12 * abs(w[0]))


@dataclass(frozen=True)
class GaussianBasis:
    """Gaussian fuzzy basis on one or more state components.

    Parameters
    ----------
    centres : sequence of float, or sequence of sequences
        Membership centres per component (state units, e.g. rad). The rules are the full grid: at most
        ``2**24`` of them (the product of the counts).
    widths : float or sequence
        Standard deviations sigma (state units), one per membership or one per component.
    components : tuple of int
        State components the basis reads (0 is x1).
    normalised : bool
        Divide by the sum of memberships (Wang's fuzzy basis functions, default) or not.
    """

    centres: Any
    widths: Any
    components: tuple[int, ...] = (0,)
    normalised: bool = True

    def __post_init__(self) -> None:
        cs = self._per_component(self.centres, "centres")
        object.__setattr__(self, "centres", tuple(tuple(float(c) for c in cc) for cc in cs))
        ws: Any = self.widths
        if not isinstance(ws, (list, tuple, np.ndarray)):
            ws = [[float(ws)] * len(cc) for cc in cs]
        elif len(cs) == 1 and not any(isinstance(w, (list, tuple, np.ndarray)) for w in ws):
            ws = [list(ws)]
        if len(ws) != len(cs):
            raise ValueError(f"widths={self.widths!r} do not match {len(cs)} components of centres")
        ws_t = []
        for cc, ww in zip(cs, ws, strict=True):
            ww = [float(w) for w in (np.full(len(cc), ww) if np.ndim(ww) == 0 else ww)]
            if len(ww) != len(cc) or not all(np.isfinite(w) and w > 0 for w in ww):
                raise ValueError(f"widths={self.widths!r} is not allowed; allowed: finite numbers > 0, one per centre")
            ws_t.append(tuple(ww))
        object.__setattr__(self, "widths", tuple(ws_t))
        comps = tuple(int(c) for c in np.atleast_1d(self.components))
        if len(comps) != len(cs) or any(c < 0 for c in comps):
            raise ValueError(f"components={self.components!r} is not allowed; allowed: {len(cs)} indices >= 0")
        object.__setattr__(self, "components", comps)
        if self.size > MAX_ROWS:
            raise ValueError(f"centres give {self.size} rules; allowed: at most {MAX_ROWS} (the product of the counts)")

    @staticmethod
    def _per_component(centres, name):
        seq = (list, tuple, np.ndarray)
        items = list(centres) if isinstance(centres, seq) else [centres]
        nested = len(items) > 0 and all(isinstance(c, seq) for c in items)
        cs = [np.asarray(c, dtype=float).reshape(-1) for c in items] if nested else [np.asarray(items, float)]
        if len(cs) == 0 or any(c.size == 0 for c in cs):
            raise ValueError(f"{name}={centres!r} is not allowed; allowed: at least one membership per component")
        if any(not np.all(np.isfinite(c)) for c in cs):
            raise ValueError(f"{name}={centres!r} is not allowed; allowed: finite numbers")
        return cs

    @classmethod
    def evenly_spaced(
        cls,
        low: float,
        high: float,
        count: int,
        width: float | None = None,
        component: int = 0,
        normalised: bool = True,
    ) -> GaussianBasis:
        """``count`` memberships with centres from ``low`` to ``high``; width defaults to the spacing."""
        if count < 1:
            raise ValueError(f"count={count!r} is not allowed; allowed: an integer >= 1 (memberships)")
        c = np.linspace(low, high, count)
        w = width if width is not None else ((high - low) / (count - 1) if count > 1 else 1.0)
        return cls(centres=tuple(c), widths=w, components=(component,), normalised=normalised)

    @classmethod
    def paper(cls, normalised: bool = True) -> GaussianBasis:
        """The paper's basis: 11 memberships on x1, centres 0, pi/10, ..., pi rad, sigma = pi/10 rad."""
        return cls.evenly_spaced(0.0, np.pi, 11, np.pi / 10, 0, normalised)

    @cached_property
    def size(self) -> int:
        """Number of rules (basis functions)."""
        return math.prod(len(c) for c in self.centres)  # exact for any grid (np.prod could overflow int64)

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector (header, then one block per component); a copy of the one computed once."""
        return self._parameters.copy()

    @cached_property
    def _parameters(self) -> np.ndarray:
        out = [1.0 if self.normalised else 0.0, float(len(self.centres)), float(self.size)]
        for comp, cc, ww in zip(self.components, self.centres, self.widths, strict=True):
            c, w = np.asarray(cc), np.asarray(ww)
            even = _even(c, w)
            h = float(c[1] - c[0]) if c.size > 1 else 1.0
            s = float(w[0])
            a = 0.5 / (s * s)
            gamma = float(exp(-2.0 * a * h * h))  # the recurrence's factor (_recurrence_start), the kernel's exp
            out += [float(comp), float(c.size), 1.0 if even else 0.0, float(c[0]), h, s, 1.0 / h, a, gamma]
            if not even:
                out += list(c) + list(w)
        return np.array(out)

    def scratch_size(self) -> int:
        """Length of the membership scratch space the kernel needs."""
        return int(sum(len(c) for c in self.centres))

    def __call__(self, x) -> np.ndarray:
        """phi(x), shape (rules,), for one state ``x`` (shape (n,))."""
        return basis_table(self.parameters(), np.asarray(x, dtype=float).reshape(1, -1))[0]
