"""A multilayer perceptron as plain arrays: the packed form the loop kernel evaluates, and its ``.npz`` file.

Hidden layers are ``relu(W h + b)`` (a select, which the loop vectorises across lanes); the one output is squashed
by ``tanh`` (a SAC actor's mean action) or clipped to [-1, 1] (a PPO actor's mean action, as stable-baselines3
clips it). Packed layout (rows, each one lane-strided in the loop): ``[layers, output kind, width_0 .. width_K]``
then per layer ``W`` (out x in, row-major) and ``b``. No torch is needed to evaluate a network.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._jit import jit, jit_inline, row_count
from .observation import ObservationSpec

OUTPUTS = ("tanh", "clip")
"""How the last layer's value becomes the action in [-1, 1]."""

FORMAT = "payloadctl-mlp-1"
"""The ``format`` entry of a policy file."""


@dataclass(frozen=True, eq=False)
class Network:
    """A fully connected network with one output.

    Parameters
    ----------
    weights : tuple of ndarray
        ``W_k`` of shape (out_k, in_k); ``in_0`` is the observation size, ``out_K`` is 1.
    biases : tuple of ndarray
        ``b_k`` of shape (out_k,).
    output : str
        One of :data:`OUTPUTS`.
    """

    weights: tuple
    biases: tuple
    output: str = "tanh"

    def __post_init__(self) -> None:
        ws = tuple(np.array(w, dtype=float) for w in self.weights)
        bs = tuple(np.array(b, dtype=float).reshape(-1) for b in self.biases)
        if not ws or len(ws) != len(bs):
            raise ValueError(f"weights and biases have {len(ws)} and {len(bs)} layers; allowed: as many, >= 1")
        for k, (w, b) in enumerate(zip(ws, bs, strict=True)):
            if w.ndim != 2 or w.shape[0] != b.size or not np.all(np.isfinite(w)) or not np.all(np.isfinite(b)):
                raise ValueError(f"layer {k} has W {w.shape} and b {b.shape}; allowed: finite, W (out, in), b (out,)")
            if k and w.shape[1] != ws[k - 1].shape[0]:
                raise ValueError(f"layer {k} takes {w.shape[1]} inputs; allowed: {ws[k - 1].shape[0]}")
        if ws[-1].shape[0] != 1:
            raise ValueError(f"the last layer has {ws[-1].shape[0]} outputs; allowed: 1")
        if self.output not in OUTPUTS:
            raise ValueError(f"output={self.output!r} is not allowed; allowed: {', '.join(OUTPUTS)}")
        object.__setattr__(self, "weights", ws)
        object.__setattr__(self, "biases", bs)

    def __eq__(self, other) -> bool:
        if not isinstance(other, Network):
            return NotImplemented
        mine, theirs = (*self.weights, *self.biases), (*other.weights, *other.biases)
        return (
            self.output == other.output
            and len(mine) == len(theirs)
            and all(a.shape == b.shape and np.array_equal(a, b) for a, b in zip(mine, theirs, strict=True))
        )

    def __hash__(self) -> int:
        return hash((self.output, *(a.tobytes() for a in (*self.weights, *self.biases))))

    @property
    def inputs(self) -> int:
        """Entries of the input."""
        return int(self.weights[0].shape[1])

    @property
    def widths(self) -> tuple[int, ...]:
        """``(in_0, out_0, .., out_K)``."""
        return (self.inputs, *(int(w.shape[0]) for w in self.weights))

    def packed(self) -> np.ndarray:
        """The network as the kernels read it."""
        head = [len(self.weights), OUTPUTS.index(self.output), *self.widths]
        body = [np.concatenate([w.reshape(-1), b]) for w, b in zip(self.weights, self.biases, strict=True)]
        return np.concatenate([np.array(head, dtype=float), *body])

    def __call__(self, obs) -> np.ndarray:
        """Actions for observations ``obs`` (..., inputs), in numpy (the reference of the kernel).

        Parameters
        ----------
        obs : array_like

        Returns
        -------
        ndarray
            Shape ``obs.shape[:-1]``, in [-1, 1].
        """
        h = np.asarray(obs, dtype=float)
        for k, (w, b) in enumerate(zip(self.weights, self.biases, strict=True)):
            h = h @ w.T + b
            if k < len(self.weights) - 1:
                h = np.maximum(h, 0.0)
        y = h[..., 0]
        return np.tanh(y) if self.output == "tanh" else np.clip(y, -1.0, 1.0)

    @classmethod
    def random(cls, inputs: int, hidden=(16, 16), seed: int = 0, output: str = "tanh", scale: float = 1.0):
        """A network of Gaussian weights (``scale / sqrt(in)``), for tests and benchmarks.

        Parameters
        ----------
        inputs : int
        hidden : tuple of int
        seed : int
        output : str
        scale : float

        Returns
        -------
        Network
        """
        rng = np.random.default_rng(seed)
        widths = (inputs, *hidden, 1)
        ws = [rng.normal(0.0, scale / math.sqrt(a), (b, a)) for a, b in zip(widths[:-1], widths[1:], strict=True)]
        bs = [rng.normal(0.0, 0.1, b) for b in widths[1:]]
        return cls(tuple(ws), tuple(bs), output)


def width_rows(packed_widths) -> int:
    """Scratch rows the kernel needs: twice the widest layer (inputs excluded)."""
    return 2 * max(int(w) for w in packed_widths[1:])


@jit_inline
def forward(p, p0, w, i0, h0, acc, L):
    """Every lane's action from the input rows ``i0 ..`` of ``w`` (lane-flat), the network packed from row ``p0``
    of ``p``; hidden values in rows ``h0 ..`` (twice the widest layer), ``acc`` one row of L scratch. The
    architecture is lane 0's (one kernel call runs one architecture). Returns nothing; the action of lane ``l`` is
    left in ``acc[l]``."""
    nl = row_count(p[p0 * L])
    kind = p[(p0 + 1) * L]
    half = 0
    for k in range(nl):
        half = max(half, row_count(p[(p0 + 3 + k) * L]))
    off = p0 + 3 + nl
    src = i0
    for k in range(nl):
        n_in, n_out = row_count(p[(p0 + 2 + k) * L]), row_count(p[(p0 + 3 + k) * L])
        dst = h0 + (k % 2) * half
        for j in range(n_out):
            b = off + n_out * n_in + j
            for l in range(L):
                acc[l] = p[b * L + l]
            for i in range(n_in):
                r, q = (off + j * n_in + i) * L, (src + i) * L
                for l in range(L):
                    acc[l] += p[r + l] * w[q + l]
            if k < nl - 1:
                for l in range(L):
                    w[(dst + j) * L + l] = max(acc[l], 0.0)
            else:
                for l in range(L):
                    w[(dst + j) * L + l] = acc[l]
        off += n_out * n_in + n_out
        src = dst
    for l in range(L):
        y = w[src * L + l]
        acc[l] = math.tanh(y) if kind == 0.0 else min(max(y, -1.0), 1.0)


def save(path, network: Network, spec: ObservationSpec, meta: dict | None = None) -> Path:
    """Write ``network`` and ``spec`` to ``path`` (``.npz``) atomically: a temporary file in the same folder,
    renamed over ``path`` once complete (a reader never sees a partial file).

    Parameters
    ----------
    path : str or Path
    network : Network
    spec : ObservationSpec
    meta : dict or None
        Plain data kept with the arrays (how the policy was made).

    Returns
    -------
    Path
    """
    path = Path(path)
    arrays = {f"W{k}": w for k, w in enumerate(network.weights)}
    arrays.update({f"b{k}": b for k, b in enumerate(network.biases)})
    header = {"format": FORMAT, "output": network.output, "spec": spec.to_dict(), "meta": meta or {}}
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            np.savez(f, header=np.array(json.dumps(header, sort_keys=True)), **arrays)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def load(path) -> tuple[Network, ObservationSpec, dict]:
    """Read a policy file written by :func:`save`.

    Parameters
    ----------
    path : str or Path

    Returns
    -------
    (Network, ObservationSpec, dict)
        The network, its observation spec and the file's ``meta``.

    Raises
    ------
    ValueError
        For a file that is not a policy file (one line naming it).
    """
    with np.load(Path(path), allow_pickle=False) as data:
        try:
            header = json.loads(str(data["header"]))
            layers = sum(1 for k in data.files if k.startswith("W"))
            ws = tuple(data[f"W{k}"] for k in range(layers))
            bs = tuple(data[f"b{k}"] for k in range(layers))
        except (KeyError, ValueError) as exc:
            raise ValueError(f"policy file {str(path)!r} is not allowed ({exc}); allowed: a file of save()") from None
    if header.get("format") != FORMAT:
        raise ValueError(f"policy file {str(path)!r} has format {header.get('format')!r}; allowed: {FORMAT!r}")
    spec = ObservationSpec(**header["spec"])
    net = Network(ws, bs, header["output"])
    if net.inputs != spec.size:
        raise ValueError(f"policy file {str(path)!r}: {net.inputs} inputs; allowed: {spec.size} (its spec)")
    return net, spec, header.get("meta", {})


@jit
def _actions(p, obs, work, acc, out):
    D = obs.shape[1]
    for e in range(obs.shape[0]):
        for i in range(D):
            work[i] = obs[e, i]
        forward(p, 0, work, 0, D, acc, 1)
        out[e] = acc[0]


def actions(network: Network, obs) -> np.ndarray:
    """Actions for observations ``obs`` (envs, inputs) by the loop's own kernel (:func:`forward`, one lane).

    Parameters
    ----------
    network : Network
    obs : array_like, shape (envs, inputs)

    Returns
    -------
    ndarray, shape (envs,)
        In [-1, 1]; equal to the law's in the loop for the same observation.
    """
    o = np.ascontiguousarray(np.asarray(obs, dtype=float).reshape(-1, network.inputs))
    work = np.zeros(network.inputs + width_rows(network.widths))
    out = np.empty(o.shape[0])
    _actions(network.packed(), o, work, np.zeros(1), out)
    return out
