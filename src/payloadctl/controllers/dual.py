"""Two actuators on one joint: a macro law on the spring preload u plus a micro law on the link torque tau.

The full Delft joint, eq. (1) of Beyhan et al. (2011), ``m L^2 phi'' + (K u r - m g L) sin phi = tau``, has a
ball-screw macro-actuator (u, m, slow: it compensates gravity under the changing payload) and a micro-actuator
(tau, N m, fast and torque-limited: precision on the gravity-compensated arm). :class:`Dual` pairs any one-joint
law as the macro law with a PD, PID or sliding-mode law as the micro law, which acts on the same error
``e = y_r - y`` with its output in N m. The loop runs it as a law of two inputs (``INPUTS = 2``): the first output
row is u (the macro's), the second tau, which the loop clips to +- the plant's ``torque_limit`` and adds to the
scheduled torque in the plant's integration.

Parameter layout ``cp`` (rows, lane-strided): a head of six sizes (the macro's and the micro's parameter rows,
state rows and scratch rows), the macro's parameters, the micro's. State ``cs``: the macro's, the micro's, then
``int tau^2 dt`` (N^2 m^2 s) and ``max |tau|`` (N m) of the applied torque so far (so a batch's final states
carry the micro-actuator's effort). ``work``: the macro's, the micro's. ``sums``: the macro's rows, the
micro's. Each sub-law's kernels run on their own slices; the macro's update sees only u, the micro's only tau
(the macro's adaptation needs no torque: the torque's effect reaches it through the error).

The kernels here are a template: :func:`pair_kernels` makes the module of one (macro, micro) pair, the same code
with ``macro`` and ``micro`` bound to the two laws' kernel modules, which the loop is compiled against (one
compiled loop per pair, cached on disk under the pair's name and a digest of both laws' sources).
"""

from __future__ import annotations

import math
import sys
import types
from dataclasses import dataclass
from types import ModuleType
from typing import Any

import numba
import numpy as np

from .._jit import jit_inline, python_function, row_count
from ..lawspec import LawSpec
from ..plants import DelftArmFull
from ._base import MODEL_ROWS, ControllerBase, model_rows
from .pid import PID
from .sliding_mode import SlidingMode

INPUTS = 2
"""Plant inputs this law commands: u (m) and the micro-actuator torque tau (N m)."""

SCRATCH_ROWS = (0.0,)
"""The template's scratch rows; a pair's module has the macro's rows followed by the micro's."""

MACRO_SCRATCH = 1
"""Rows of ``sums`` that belong to the macro law (a pair's module: ``len(macro.SCRATCH_ROWS)``)."""

macro: Any = None
"""The macro law's kernel module (a pair's module binds it; see :func:`pair_kernels`)."""
micro: Any = None
"""The micro law's kernel module (a pair's module binds it)."""

HEAD = 6
PA, PB, NA, NB, WA, WB = range(HEAD)  # head rows: parameter, state and work rows of the macro and the micro law
EFFORT_ROWS = 2
"""State rows after the two laws': ``int tau^2 dt`` (N^2 m^2 s) and ``max |tau|`` (N m)."""

MICRO_LAWS = (PID, SlidingMode)
"""Classes a micro law may be: PD and PID (:class:`PID`, gains in N m per rad, ...) and sliding mode
(:class:`SlidingMode` with constant nominal drift and gain: ``nominal_gain = 1 / (m L^2)``, 1/(kg m^2))."""


@jit_inline
def _sizes(cp, L):
    """The head's six sizes (read from lane 0: the lanes of one kernel call share the layout, ``Dual.layout``)."""
    return (
        row_count(cp[PA * L]),
        row_count(cp[PB * L]),
        row_count(cp[NA * L]),
        row_count(cp[NB * L]),
        row_count(cp[WA * L]),
        row_count(cp[WB * L]),
    )


@jit_inline
def command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n):
    """u (row 0 of ``u_out``) by the macro law, tau (row 1) by the micro law, each on its own slices."""
    pa, pb, na, nb, wa, wb = _sizes(cp, L)
    a0, b0, sa = HEAD * L, (HEAD + pa) * L, MACRO_SCRATCH * L
    macro.command(cp[a0:b0], bp, cs[: na * L], work[: wa * L], sums[:sa], xm, ref, model, u_out, L, n)
    micro.command(
        cp[b0 : b0 + pb * L], bp, cs[na * L : (na + nb) * L], work[wa * L : (wa + wb) * L], sums[sa:], xm, ref,
        model, u_out[L:], L, n,
    )  # fmt: skip


@jit_inline
def update(cp, cs, work, sums, xm, ref, model, u, dt, L, n):
    """Each law's update with its own applied input (u: row 0, tau: row 1); the torque's effort rows."""
    pa, pb, na, nb, wa, wb = _sizes(cp, L)
    a0, b0, sa = HEAD * L, (HEAD + pa) * L, MACRO_SCRATCH * L
    macro.update(cp[a0:b0], cs[: na * L], work[: wa * L], sums[:sa], xm, ref, model, u[:L], dt, L, n)
    micro.update(
        cp[b0 : b0 + pb * L], cs[na * L : (na + nb) * L], work[wa * L : (wa + wb) * L], sums[sa:], xm, ref, model,
        u[L:], dt, L, n,
    )  # fmt: skip
    e0 = (na + nb) * L
    for l in range(L):
        tau = u[L + l]
        cs[e0 + l] += tau * tau * dt  # int tau^2 dt, exact for tau held over the sample
        cs[e0 + L + l] = max(cs[e0 + L + l], abs(tau))


@jit_inline
def model_payload(cp, cs, m_true, l, L):
    """The macro law's model payload, kg (the micro law has no model)."""
    pa = row_count(cp[PA * L])
    na = row_count(cp[NA * L])
    return macro.model_payload(cp[HEAD * L : (HEAD + pa) * L], cs[: na * L], m_true, l, L)


_TEMPLATE = ("_sizes", "command", "update", "model_payload")
_PAIRS: dict = {}


def pair_kernels(macro_kernels: ModuleType, micro_kernels: ModuleType) -> ModuleType:
    """The kernel module of one (macro, micro) pair: this module's kernels with ``macro`` and ``micro`` bound.

    Made once per pair in a process. Its name ``payloadctl.controllers.dual__<macro>__<micro>`` names its compiled
    loop (and numba's cache files); ``PARTS`` lists the two modules, whose sources the loop's cache tag covers.

    Parameters
    ----------
    macro_kernels, micro_kernels : module
        The two laws' kernel modules (``controller.kernels``).

    Returns
    -------
    module
    """
    key = (macro_kernels, micro_kernels)
    hit = _PAIRS.get(key)
    if hit is not None:
        return hit
    tail = f"{macro_kernels.__name__.rsplit('.', 1)[-1]}__{micro_kernels.__name__.rsplit('.', 1)[-1]}"
    module = ModuleType(f"{__name__}__{tail}")
    own = sys.modules[__name__]
    g = dict(vars(own))
    g.update(
        macro=macro_kernels,
        micro=micro_kernels,
        SCRATCH_ROWS=tuple(macro_kernels.SCRATCH_ROWS) + tuple(micro_kernels.SCRATCH_ROWS),
        MACRO_SCRATCH=len(macro_kernels.SCRATCH_ROWS),
        USES_MODEL=bool(getattr(macro_kernels, "USES_MODEL", True)),
        MODEL_SENSITIVITY=bool(getattr(macro_kernels, "MODEL_SENSITIVITY", False)),
        PARTS=(macro_kernels, micro_kernels),
    )
    for name in _TEMPLATE:  # in order: a later kernel calls the copies of the earlier ones
        kernel = getattr(own, name)
        py = python_function(kernel)
        fn = types.FunctionType(py.__code__, g, f"{name}__{tail}", py.__defaults__, py.__closure__)
        fn.__qualname__ = f"{py.__qualname__}__{tail}"
        options = {k: v for k, v in getattr(kernel, "targetoptions", {}).items() if k != "nopython"}
        g[name] = numba.njit(**options)(fn) if hasattr(kernel, "targetoptions") else fn
    vars(module).update({k: v for k, v in g.items() if not k.startswith("__")})
    module.__file__ = own.__file__
    _PAIRS[key] = module
    return module


def _check_macro(law) -> None:
    if not isinstance(law, ControllerBase) or getattr(law.kernels, "INPUTS", 1) != 1:
        raise ValueError(f"macro={law!r} is not allowed; allowed: a one-joint law of one input (smc, afc, pid, ...)")


def _check_micro(law) -> None:
    if not isinstance(law, MICRO_LAWS) or law.model_plant() is not None:
        raise ValueError(
            f"micro={type(law).__name__} is not allowed; allowed: a PID (a PD with integral_gain 0) or a "
            "SlidingMode without nominal_plant (constant nominal_drift and nominal_gain), gains in N m"
        )


@dataclass(frozen=True)
class Dual(ControllerBase):
    """A macro law on the first input u and a micro law on the second input tau (N m) of a two-input plant.

    ``u = macro(e)``, ``tau = micro(e)`` with ``e = y_r - y``, both laws stepped every sample on the same
    measurement and reference; the loop applies ``sat(u)`` (the plant's input limits, then its actuator block)
    and ``sat(tau)`` to ``[-torque_limit, torque_limit]`` of :class:`~payloadctl.plants.DelftArmFull`; each law's
    update sees its own applied input. The micro law's gains are in N m per rad (positive: a positive torque
    accelerates the joint), the macro law's as on the macro-only plant.

    Parameters
    ----------
    macro : controller
        Any one-joint law of one input (the paper's SMC or AFC, a PID, ...).
    micro : PID or SlidingMode
        The micro law, of the macro law's order: a PD (:func:`micro_pd`), a PID (:func:`micro_pid`) or a
        sliding-mode law with constant nominal drift and gain (no model plant), output in N m.
    """

    macro: Any
    micro: Any

    def __post_init__(self) -> None:
        _check_macro(self.macro)
        _check_micro(self.micro)
        if self.micro.order != self.macro.order:
            raise ValueError(f"micro has order {self.micro.order}; allowed: the macro law's order {self.macro.order}")

    @property
    def order(self) -> int:
        """The plant order n of both laws."""
        return int(self.macro.order)

    @property
    def kernels(self) -> ModuleType:
        """The pair's kernel module (:func:`pair_kernels`)."""
        return pair_kernels(self.macro.kernels, self.micro.kernels)

    def _sizes(self) -> tuple[int, ...]:
        a, b = self.macro, self.micro
        return (
            a.parameters().size, b.parameters().size, a.init_state().size, b.init_state().size,
            a.work_size(), b.work_size(),
        )  # fmt: skip

    def parameters(self) -> np.ndarray:
        """``[head of six sizes, macro parameters, micro parameters]``."""
        head = np.array(self._sizes(), dtype=float)
        return np.concatenate([head, self.macro.parameters(), self.micro.parameters()])

    def basis_parameters(self) -> np.ndarray:
        """The macro law's basis (the micro law has none)."""
        return self.macro.basis_parameters()

    def work_size(self) -> int:
        """The macro's scratch rows plus the micro's."""
        return int(self.macro.work_size() + self.micro.work_size())

    def init_state(self) -> np.ndarray:
        """``[macro state, micro state, int tau^2 dt = 0, max |tau| = 0]``."""
        return np.concatenate([self.macro.init_state(), self.micro.init_state(), np.zeros(EFFORT_ROWS)])

    def model_plant(self):
        """The macro law's model plant (or None)."""
        return self.macro.model_plant()

    def layout(self) -> tuple:
        """What runs of one kernel call share: the sizes of both laws' arrays and their own layouts."""
        return ("dual", self._sizes(), self.macro.layout(), self.micro.layout())

    def torque_effort(self, state) -> tuple[float, float]:
        """``(int tau^2 dt, max |tau|)`` of the applied micro torque, N^2 m^2 s and N m, from a final state."""
        s = np.asarray(state, dtype=float)
        na, nb = self._sizes()[2:4]
        return float(s[na + nb]), float(s[na + nb + 1])

    def step(
        self, x, reference, state, *, sample_time: float, input_limits=(-np.inf, np.inf), torque_limit=np.inf,
        payload=None,
    ):  # fmt: skip
        """One sample of both laws (see the one-joint laws' ``step``).

        Parameters
        ----------
        x, reference, state, sample_time, input_limits, payload
            As the one-joint laws' ``step``.
        torque_limit : float
            The micro torque's limit, N m (the applied tau is clipped to +- it).

        Returns
        -------
        u : ndarray, shape (2,)
            Applied (saturated) u (m) and tau (N m).
        new_state : ndarray
        """
        K = self.kernels
        cp, bp = self.parameters(), self.basis_parameters()
        cs = np.array(state, dtype=float, copy=True)
        xm = np.ascontiguousarray(np.asarray(x, dtype=float).reshape(-1))
        ref = np.ascontiguousarray(np.asarray(reference, dtype=float).reshape(-1))
        if xm.size != self.order or ref.size != self.order + 1:
            raise ValueError(
                f"x has {xm.size} and reference {ref.size} entries; allowed: {self.order} and {self.order + 1}"
            )
        model = np.zeros(MODEL_ROWS)
        plant = self.model_plant()
        if plant is not None:
            m_true = plant.default_payload if payload is None else float(payload)
            model[:] = model_rows(plant, xm, float(K.model_payload(cp, cs, m_true, 0, 1)))
        work, out = np.zeros(max(self.work_size(), 1)), np.empty(INPUTS)
        sums = np.empty(max(len(K.SCRATCH_ROWS), 1))
        K.command(cp, bp, cs, work, sums, xm, ref, model, out, 1, self.order)
        limit = float(torque_limit)
        applied = np.array(
            [min(max(float(out[0]), input_limits[0]), input_limits[1]), min(max(float(out[1]), -limit), limit)]
        )
        K.update(cp, cs, work, sums, xm, ref, model, applied, float(sample_time), 1, self.order)
        return applied, cs


def joint_inertia(plant, payload: float | None = None) -> float:
    """``m L^2`` of the full joint at ``payload`` (kg; default the middle of the paper's range, 1.175 kg), kg m^2."""
    m = 0.5 * sum(plant.payload_range) if payload is None else float(payload)
    return m * plant.link_length**2


def micro_pd(plant, bandwidth: float = 20.0, damping_ratio: float = 1.0, payload: float | None = None) -> PID:
    """A micro PD for ``J phi'' = tau``: ``Kp = J w^2``, ``Kd = 2 zeta J w`` (N m/rad, N m s/rad), J at ``payload``.

    A PID without integral (``integral_gain = 0``) whose back-calculation is switched off (``tracking_time``
    1e6 s: a saturated torque leaves no bias), derivative filter ``T_f = 0.1 / w``.

    Parameters
    ----------
    plant : DelftArmFull
    bandwidth : float
        w, rad/s, > 0.
    damping_ratio : float
        zeta, > 0.
    payload : float or None
        The design payload, kg.

    Returns
    -------
    PID
    """
    w, z = float(bandwidth), float(damping_ratio)
    if not (math.isfinite(w) and w > 0 and math.isfinite(z) and z > 0):
        raise ValueError(f"bandwidth={bandwidth!r}, damping_ratio={damping_ratio!r}; allowed: finite numbers > 0")
    j = joint_inertia(plant, payload)
    return PID(proportional_gain=j * w * w, integral_gain=0.0, derivative_gain=2.0 * z * j * w,
               derivative_filter=0.1 / w, tracking_time=1e6, initial_integral=0.0)  # fmt: skip


def micro_pid(plant, bandwidth: float = 20.0, payload: float | None = None) -> PID:
    """A micro PID for ``J phi'' = tau``, the three poles at ``-w``: ``Kp = 3 J w^2``, ``Ki = J w^3``,
    ``Kd = 3 J w``; ``T_f = 0.1 / w``, back-calculation ``T_t = 1 / w``.

    Parameters
    ----------
    plant : DelftArmFull
    bandwidth : float
        w, rad/s, > 0.
    payload : float or None
        The design payload, kg.

    Returns
    -------
    PID
    """
    w = float(bandwidth)
    if not (math.isfinite(w) and w > 0):
        raise ValueError(f"bandwidth={bandwidth!r} is not allowed; allowed: a finite number > 0 (rad/s)")
    j = joint_inertia(plant, payload)
    return PID(proportional_gain=3.0 * j * w * w, integral_gain=j * w**3, derivative_gain=3.0 * j * w,
               derivative_filter=0.1 / w, tracking_time=1.0 / w, initial_integral=0.0)  # fmt: skip


def held_macro(plant, payload: float | None = None) -> PID:
    """A macro "law" that holds u at the holding input of ``payload`` (kg; default the middle of the paper's
    range): a PID of zero gains whose integral starts there, for the micro-only comparison."""
    m = 0.5 * sum(plant.payload_range) if payload is None else float(payload)
    return PID(proportional_gain=0.0, integral_gain=0.0, derivative_gain=0.0, initial_integral=plant.holding_input(m))


def _default(plant):
    """SMC at the paper's V-A gains plus a micro PD of 20 rad/s, on the full joint only."""
    if not isinstance(plant, DelftArmFull):
        return None
    from .sliding_mode import SPEC as SMC

    return Dual(macro=SMC.instance(plant), micro=micro_pd(plant))


SPEC = LawSpec(name="dual", cls=Dual, default=_default)
"""Macro plus micro law, ``dual``: on the full joint (``arm_full``) only, the paper's SMC plus a micro PD."""
