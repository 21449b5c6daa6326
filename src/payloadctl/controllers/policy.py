"""A learned policy as a control law: a small MLP evaluated inside the loop kernel, no torch needed.

Parameter layout ``cp`` (one row per entry, lane-strided): the order, the observation spec
(``payloadctl.learning.observation.PACKED`` rows from row 1), the output gain, then the packed network
(``payloadctl.learning.network``). Controller state ``cs``: the observation state (sample counter within a hold,
the sum of the errors, the action and error histories, the held input). ``work`` rows: the observation, then the
network's hidden values. The policy decides every ``hold`` samples and holds its input in between, exactly as the
vectorised environment it was trained in (``payloadctl.learning.vector_env``).
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field
from importlib import resources
from types import ModuleType

import numpy as np

from .. import _validate as v
from .._jit import jit_inline
from ..lawspec import LawSpec, Range, paper_plants
from ..learning import network as nw
from ..learning import observation as ob
from ._base import ControllerBase

SCRATCH_ROWS = (0.0,)
USES_MODEL = False  # the policy reads no model of the plant

SPEC0 = 1  # first row of the observation spec in cp
GAIN = SPEC0 + ob.PACKED  # the output gain
NET0 = GAIN + 1  # first row of the network


@jit_inline
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """At a decision (counter 0) the network's input ``u_mid + u_half clip(gain a)``; else the held input."""
    H = int(cp[(SPEC0 + ob.HISTORY) * L])
    held = ob.held_row(H)
    decide = False
    for l in range(L):
        decide = decide or cs[ob.COUNT * L + l] == 0.0
    if decide:
        D = ob.BASE + 2 * H
        for l in range(L):
            ob.features(cp, SPEC0, cs, 0, xm, ref, work, 0, l, L)
        nw.forward(cp, NET0, work, 0, D, sums, L)
        for l in range(L):
            u = ob.action_input(cp, SPEC0, cp[GAIN * L + l] * sums[l], l, L)
            u_out[l] = u if cs[ob.COUNT * L + l] == 0.0 else cs[held * L + l]
    else:
        for l in range(L):
            u_out[l] = cs[held * L + l]


@jit_inline
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """At a decision the observation state takes the error and the applied input; the counter advances."""
    H = int(cp[(SPEC0 + ob.HISTORY) * L])
    held = ob.held_row(H)
    for l in range(L):
        if cs[ob.COUNT * L + l] == 0.0:
            ob.advance(cp, SPEC0, cs, 0, xm, ref, u[l], l, L)
            cs[held * L + l] = u[l]
        c = cs[ob.COUNT * L + l] + 1.0
        cs[ob.COUNT * L + l] = 0.0 if c >= cp[(SPEC0 + ob.HOLD) * L + l] else c


@jit_inline
def model_payload(cp, cs, m_true, l, L):
    """The policy uses no model: the payload is irrelevant (returns the true one)."""
    return m_true


@dataclass(frozen=True)
class LearnedPolicy(ControllerBase):
    """A policy network ``a = pi(o)`` on the observation ``o`` of :class:`~payloadctl.learning.ObservationSpec`.

    Every ``spec.hold`` samples the loop computes the observation (errors, reference, the sum of the errors and a
    history of actions and errors, each squashed into (-1, 1)), evaluates the network (ReLU hidden layers, a
    ``tanh`` or clipped output in [-1, 1]) and commands ``u = u_mid + u_half clip(gain a, -1, 1)``, held until the
    next decision. Trained by ``payloadctl train``; a policy file is read by :meth:`from_file`.

    Parameters
    ----------
    network : Network
        The weights (``payloadctl.learning.network.Network``), inputs ``spec.size``.
    spec : ObservationSpec
        Observation scaling, history length, decision interval and input range.
    output_gain : float
        gain, > 0, on the network's action before it is clipped (1: the trained policy).
    order : int
        Plant order; 2 (the observation reads x1, x2 and y_r, y_r', y_r'').
    source : str
        Where the weights came from (a file name), for reports.
    """

    network: nw.Network = field(default_factory=lambda: nw.Network.random(ob.ObservationSpec().size))
    spec: ob.ObservationSpec = field(default_factory=ob.ObservationSpec)
    output_gain: float = 1.0
    order: int = 2
    source: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.network, nw.Network):
            raise ValueError(f"network={self.network!r} is not allowed; allowed: a payloadctl.learning Network")
        if not isinstance(self.spec, ob.ObservationSpec):
            raise ValueError(f"spec={self.spec!r} is not allowed; allowed: an ObservationSpec")
        if self.network.inputs != self.spec.size:
            raise ValueError(
                f"network takes {self.network.inputs} inputs; allowed: {self.spec.size} (the spec's observation)"
            )
        v.positive("output_gain", self.output_gain)
        if self.order != 2:
            raise ValueError(f"order={self.order!r} is not allowed; allowed: 2")

    @classmethod
    def from_file(cls, path, **changes) -> LearnedPolicy:
        """The policy stored at ``path`` (``payloadctl.learning.network.save``).

        Parameters
        ----------
        path : str or Path
        **changes
            Other fields (``output_gain``).

        Returns
        -------
        LearnedPolicy
        """
        net, spec, _ = nw.load(path)
        return cls(network=net, spec=spec, source=str(path), **changes)

    @classmethod
    def shipped(cls, scenario: str) -> LearnedPolicy | None:
        """The policy shipped for ``scenario`` (``payloadctl/policies/<scenario>.npz``), None if there is none.

        Parameters
        ----------
        scenario : str

        Returns
        -------
        LearnedPolicy or None
        """
        f = resources.files("payloadctl") / "policies" / f"{scenario}.npz"
        if not f.is_file():
            return None
        with resources.as_file(f) as path:
            out = cls.from_file(path)
        return cls(network=out.network, spec=out.spec, source=f"payloadctl/policies/{scenario}.npz")

    @property
    def kernels(self) -> ModuleType:
        """This law's kernel module."""
        return sys.modules[__name__]

    def parameters(self) -> np.ndarray:
        """``[n, spec, output gain, network]``."""
        head = np.array([float(self.order)])
        return np.concatenate([head, self.spec.packed(), [float(self.output_gain)], self.network.packed()])

    def work_size(self) -> int:
        """The observation and the hidden values."""
        return self.spec.size + nw.width_rows(self.network.widths)

    def init_state(self) -> np.ndarray:
        """The observation state at the start: zeros."""
        return self.spec.initial_state()

    def layout(self) -> tuple:
        """The architecture: runs of one kernel call share it (the kernel reads it from lane 0)."""
        return ("mlp", self.network.widths, self.network.output, self.spec.history)

    def model_plant(self):
        """The policy uses no model of the plant."""
        return None


def _shipped(name: str):
    return lambda plant: LearnedPolicy.shipped(name)


SPEC = LawSpec(
    name="policy",
    cls=LearnedPolicy,
    default=paper_plants(arm=_shipped("paper_va"), servo=_shipped("paper_vb")),
    space={"output_gain": Range(0.5, 2.0, log=True)},
)
"""The learned policy, ``policy``: the policies shipped in ``payloadctl/policies`` for V-A and V-B."""
