"""Gaussian fuzzy basis functions phi(x) (Wang's fuzzy basis functions), eq. (6) of Beyhan et al. (2011).

Membership ``mu_i(x_j) = exp(-((x_j - c_i)/sigma_i)^2 / 2)`` on chosen state components; several components
combine by the product t-norm on the full grid of rules. ``phi_i = mu_i / sum(mu)`` when normalised (default).

The kernel is on the controller's hot path. With evenly spaced centres and one width per component (the paper's
case) all memberships of a component follow from two exponentials and a recurrence: with
``q = exp(-h^2/sigma^2)`` the ratio ``mu_{i+1}/mu_i`` is multiplied by ``q`` from one centre to the next.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._jit import jit, jit_inline

# header of the kernel parameter vector, then one block per input component
_HEADER = 3  # normalised, number of inputs, number of rules
_BLOCK = 10  # component, count, even, c0, h, sigma, q, sqrt(q), 1/h, h/sigma^2


@jit_inline
def _memberships(bp, base, xj, normalised, mu, offset):
    """Memberships of one input component into ``mu[offset:offset+count]``."""
    count = int(bp[base + 1])
    if bp[base + 2] == 1.0:  # evenly spaced centres, one width: two exponentials and a recurrence
        c0, h, s, q, sq = bp[base + 3], bp[base + 4], bp[base + 5], bp[base + 6], bp[base + 7]
        inv_h, h_s2 = bp[base + 8], bp[base + 9]  # precomputed: no division on the per-sample path
        k = int(math.floor((xj - c0) * inv_h + 0.5)) if count > 1 else 0
        k = min(max(k, 0), count - 1)
        d = xj - (c0 + k * h)
        arg = min(max(h_s2 * d, -700.0), 700.0)
        E = math.exp(arg)
        # scale-free when normalised: the nearest membership is taken as 1
        mu[offset + k] = 1.0 if normalised else math.exp(-0.5 * (d / s) ** 2)
        r = E * sq  # mu_{k+1} / mu_k
        for i in range(k, count - 1):
            mu[offset + i + 1] = mu[offset + i] * r
            r *= q
        ri = sq / E  # mu_{k-1} / mu_k
        for i in range(k, 0, -1):
            mu[offset + i - 1] = mu[offset + i] * ri
            ri *= q
    else:
        start = base + _BLOCK
        for i in range(count):
            c = bp[start + i]
            s = bp[start + count + i]
            mu[offset + i] = math.exp(-0.5 * ((xj - c) / s) ** 2)
    return count


@jit_inline
def basis_raw_into(bp, x, mu, mu_off, phi, phi_off):
    """Unnormalised rule activations into ``phi[phi_off:]``; returns the factor that normalises them.

    The factor is ``1 / sum(phi)`` for a normalised basis (1 otherwise): the controller applies it to its
    weighted sums and to ``phi`` separately, so the sum is not on the path from the state to the input.
    """
    normalised = bp[0] == 1.0
    n_inputs = int(bp[1])
    rules = int(bp[2])
    base = _HEADER
    if n_inputs == 1:
        _memberships(bp, base, x[int(bp[base])], normalised, phi, phi_off)
    else:
        offset = mu_off
        for _ in range(n_inputs):
            count = _memberships(bp, base, x[int(bp[base])], normalised, mu, offset)
            offset += count
            base += _BLOCK + (0 if bp[base + 2] == 1.0 else 2 * count)
        for r in range(rules):  # product t-norm over the grid, first component fastest
            rem = r
            val = 1.0
            base = _HEADER
            offset = mu_off
            for _ in range(n_inputs):
                count = int(bp[base + 1])
                val *= mu[offset + rem % count]
                rem //= count
                offset += count
                base += _BLOCK + (0 if bp[base + 2] == 1.0 else 2 * count)
            phi[phi_off + r] = val
    if not normalised:
        return 1.0
    total = 0.0
    for r in range(rules):
        total += phi[phi_off + r]
    return 1.0 / total if total > 0.0 else 1.0


@jit_inline
def basis_into(bp, x, mu, mu_off, phi, phi_off):
    """``basis_eval`` writing ``phi`` from ``phi[phi_off]`` and using ``mu`` from ``mu[mu_off]`` (no array views)."""
    scale = basis_raw_into(bp, x, mu, mu_off, phi, phi_off)
    if scale != 1.0:
        for r in range(int(bp[2])):
            phi[phi_off + r] *= scale


@jit
def basis_eval(bp, x, mu, phi):
    """Fill ``phi`` (shape (rules,)) with the fuzzy basis at state ``x``; ``mu`` is scratch space."""
    basis_into(bp, x, mu, 0, phi, 0)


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
        Membership centres per component (state units, e.g. rad).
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

    @property
    def size(self) -> int:
        """Number of rules (basis functions)."""
        return int(np.prod([len(c) for c in self.centres]))

    def parameters(self) -> np.ndarray:
        """Kernel parameter vector (header, then one block per component)."""
        out = [1.0 if self.normalised else 0.0, float(len(self.centres)), float(self.size)]
        for comp, cc, ww in zip(self.components, self.centres, self.widths, strict=True):
            c, w = np.asarray(cc), np.asarray(ww)
            even = _even(c, w)
            h = float(c[1] - c[0]) if c.size > 1 else 1.0
            s = float(w[0])
            q = math.exp(-((h / s) ** 2))
            out += [float(comp), float(c.size), 1.0 if even else 0.0, float(c[0]), h, s, q, math.sqrt(q)]
            out += [1.0 / h, h / (s * s)]
            if not even:
                out += list(c) + list(w)
        return np.array(out)

    def scratch_size(self) -> int:
        """Length of the membership scratch space the kernel needs."""
        return int(sum(len(c) for c in self.centres))

    def __call__(self, x) -> np.ndarray:
        """phi(x), shape (rules,), for one state ``x`` (shape (n,))."""
        phi = np.empty(self.size)
        mu = np.empty(self.scratch_size())
        basis_eval(self.parameters(), np.asarray(x, dtype=float).reshape(-1), mu, phi)
        return phi
