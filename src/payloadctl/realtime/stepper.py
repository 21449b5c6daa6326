"""One controller sample and the reference, with buffers allocated once: the real-time loop's compute step.

:class:`Stepper` runs the law's own loop kernels (``controller.kernels``: ``command``, ``update``,
``model_payload``; one lane, as ``ControllerBase.step``). :class:`Reference` is the simulation's
critically damped prefilter ``(s + omega)^n`` (the loop's ``_prefilter_transition``, ``_prefilter_apply`` and
``_reference``), exact for the piecewise-constant set-point, started at x(0), split exactly at set-point switches
inside a sample.
"""

from __future__ import annotations

import numpy as np

from .._jit import jit
from ..controllers import MODEL_ROWS, model_step
from ..plants import GENERIC, plant_fg
from ..schedules import Schedule
from ..simulation import engine
from ..simulation.setup import prefilter_matrices


class Stepper:
    """A controller's law, sample by sample, without allocation of arrays after construction.

    The law's own loop kernels (``controller.kernels``: ``command``, ``update``, ``model_payload``, one lane, as
    ``ControllerBase.step``); a law with a model plant gets its model rows (f, g, df/dm, dg/dm) exactly as
    the simulation loop computes them.

    Parameters
    ----------
    controller : controller object
        A payloadctl controller (``scenario.controller("afc")``).
    sample_time : float
        Ts, s (the adaptation is integrated over it).
    input_limits : (float, float)
        Actuator limits, plant input units (V for the servo).
    state : array or None
        Initial controller state (default ``controller.init_state()``); ``state`` is updated in place.
    payload : float or None
        The payload, kg, that an oracle law is told at first (default: the model plant's ``default_payload``);
        ``step(..., payload=m)`` tells it the payload of that sample (a pick-and-place cycle changes it).
    """

    def __init__(self, controller, sample_time: float, input_limits, state=None, payload=None) -> None:
        n = int(controller.order)
        self.order = n
        self.controller = controller
        self.sample_time = float(sample_time)
        self._law = controller.kernels
        self._cp = np.ascontiguousarray(controller.parameters(), dtype=float)
        self._bp = np.ascontiguousarray(controller.basis_parameters(), dtype=float)
        self.state = np.array(controller.init_state() if state is None else state, dtype=float)
        self._work = np.zeros(controller.work_size())
        self._sums = np.zeros(max(len(self._law.SCRATCH_ROWS), 1))
        self._xm = np.zeros(n)
        self._ref = np.zeros(n + 1)
        self._model = np.zeros(MODEL_ROWS)
        self._ucmd, self._uu = np.zeros(1), np.zeros(1)
        self._ulo, self._uhi = float(input_limits[0]), float(input_limits[1])
        self._plant = controller.model_plant()
        self._mkind = -1 if self._plant is None else int(self._plant.kind)
        self._mp = np.zeros(1) if self._plant is None else np.ascontiguousarray(self._plant.parameters())
        self._payload = 0.0
        if self._plant is not None:
            self._payload = float(self._plant.default_payload if payload is None else payload)

    def _model_rows(self) -> None:
        m = float(self._law.model_payload(self._cp, self.state, self._payload, 0, 1))
        dm = model_step(m)
        if self._mkind == GENERIC:  # a user plant's f and g, in Python
            f, g = self._plant.f(self._xm, m), self._plant.g(self._xm, m)
            f2, g2 = self._plant.f(self._xm, m + dm), self._plant.g(self._xm, m + dm)
        else:
            f, g = plant_fg(self._mkind, self._mp, self._xm, 0, 1, m)
            f2, g2 = plant_fg(self._mkind, self._mp, self._xm, 0, 1, m + dm)
        self._model[0], self._model[1] = f, g
        self._model[2], self._model[3] = (f2 - f) / dm, (g2 - g) / dm

    def step(self, x, reference, payload: float | None = None) -> tuple[float, float]:
        """One sample: the law at measured state ``x`` (n,) and reference ``(y_r, .., y_r^(n))`` (n + 1,).

        Parameters
        ----------
        x : array, shape (n,)
            Measured state (rad, rad/s, ...).
        reference : array, shape (n + 1,)
            ``(y_r, .., y_r^(n))``.
        payload : float or None
            The payload of this sample, kg, for a law told the true payload (an oracle: ``ct_oracle``); it is
            kept for the next samples. None: the last one given (at first, the constructor's).

        Returns
        -------
        u_cmd, u : float
            Commanded and applied (clamped to the input limits) input, plant input units. ``state`` has
            been advanced over one sample with the applied input.
        """
        self._xm[:] = x
        self._ref[:] = reference
        if payload is not None:
            self._payload = float(payload)
        if self._plant is not None:
            self._model_rows()
        K = self._law
        K.command(self._cp, self._bp, self.state, self._work, self._sums, self._xm, self._ref, self._model,
                  self._ucmd, 1, self.order)  # fmt: skip
        self._uu[0] = min(max(self._ucmd[0], self._ulo), self._uhi)  # the actuator limit
        K.update(self._cp, self.state, self._work, self._sums, self._xm, self._ref, self._model, self._uu,
                 self.sample_time, 1, self.order)  # fmt: skip
        return float(self._ucmd[0]), float(self._uu[0])


@jit
def _reference_step(prefilter, state, setpoint, times, ref, n):
    """``(y_r, .., y_r^(n))`` at ``t`` into ``ref``, then the prefilter state ``z`` advanced to ``t1`` (s).

    ``prefilter = (pf_on, pf_a, pf_np, omega, E_Ts, E)`` (its matrices, rad/s and scratch), ``state = (z, zt)``,
    ``setpoint = (times, values)`` of r(t) (s, rad), ``times = (t, t1, tol)`` (s)."""
    pf_on, pf_a, pf_np, omega, E_Ts, E = prefilter
    z, zt = state
    sp_t, sp_v = setpoint
    t, t1, tol = times
    j = 0
    while j + 1 < sp_t.shape[0] and sp_t[j + 1] <= t + tol:
        j += 1
    r = sp_v[j]
    if not pf_on:
        z[0] = r
    engine.reference(pf_on, pf_a, z, r, ref, 0, 1, n)
    if not pf_on:
        return
    if not (j + 1 < sp_t.shape[0] and sp_t[j + 1] < t1 - tol):
        engine.prefilter_apply(E_Ts, z, r, zt, 0, 1, n)
        return
    tp = t
    while j + 1 < sp_t.shape[0] and sp_t[j + 1] < t1 - tol:  # set-point switches inside the sample, exactly
        engine.prefilter_transition(pf_np, omega, sp_t[j + 1] - tp, E)
        engine.prefilter_apply(E, z, sp_v[j], zt, 0, 1, n)
        tp = sp_t[j + 1]
        j += 1
    engine.prefilter_transition(pf_np, omega, t1 - tp, E)
    engine.prefilter_apply(E, z, sp_v[j], zt, 0, 1, n)


class Reference:
    """The prefiltered reference of :func:`payloadctl.simulate`, one sample at a time.

    Parameters
    ----------
    setpoint : Schedule
        r(t), rad.
    order : int
        Plant order n.
    omega : float
        Prefilter frequency, rad/s (0: r(t) unfiltered, derivatives zero).
    sample_time : float
        Ts, s.
    x0 : array, shape (n,)
        Initial plant state: the prefilter starts there.
    """

    def __init__(self, setpoint: Schedule, order: int, omega: float, sample_time: float, x0) -> None:
        n = int(order)
        self.order, self.omega, self.sample_time = n, float(omega), float(sample_time)
        self._a, self._powers = prefilter_matrices(n, self.omega)
        self._E_Ts, self._E = np.empty((n, n)), np.empty((n, n))
        engine.prefilter_transition(self._powers, self.omega, self.sample_time, self._E_Ts)
        self._sp_t = np.asarray(setpoint.times, dtype=float)
        self._sp_v = np.asarray(setpoint.values, dtype=float)
        self._z = np.array(x0, dtype=float)
        self._zt = np.empty(n)
        self.ref = np.zeros(n + 1)
        """``(y_r, .., y_r^(n))`` of the last :meth:`step` (rad, rad/s, ...)."""

    def reset(self, x0) -> None:
        """Start the prefilter again at the state ``x0`` (n,), for sample 0."""
        self._z[:] = x0

    def step(self, k: int) -> np.ndarray:
        """The reference at ``t_k = k Ts`` (returns :attr:`ref`), then advance the prefilter to ``t_k+1``.

        Samples must be taken in order; a skipped sample is advanced by :meth:`step` all the same.
        """
        Ts = self.sample_time
        _reference_step(
            (self.omega > 0.0, self._a, self._powers, self.omega, self._E_Ts, self._E), (self._z, self._zt),
            (self._sp_t, self._sp_v), (k * Ts, (k + 1) * Ts, 1e-9 * Ts), self.ref, self.order,
        )  # fmt: skip
        return self.ref
