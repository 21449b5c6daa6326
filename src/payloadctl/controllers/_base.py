"""The step interface shared by all controllers: state passed in and returned, never kept on the object.

A control law is a module with a frozen dataclass (its parameters, validated) and three loop kernels:
``command(cp, bp, cs, work, sums, xm, ref, model, u_out, L, n)``, ``update(cp, cs, work, sums, xm, ref, model, u,
dt, L, n)`` and ``model_payload(cp, cs, m_true, l, L)``, plus ``SCRATCH_ROWS`` (a tuple whose length is the
number of rows of lane values the two kernels share in ``sums``). The simulation loop is compiled against the
law's module (``controller.kernels``), so adding a law changes no loop; see ``simulation/_kernels.py``.
"""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

import numpy as np

MODEL_ROWS = 4
"""Rows of the ``model`` array the kernels receive: f, g, df/dm, dg/dm of the law's model plant."""


def model_step(payload: float) -> float:
    """Payload step of the forward difference giving df/dm and dg/dm (the loop's own rule).

    Parameters
    ----------
    payload : float
        The model's payload, kg.

    Returns
    -------
    float
        The step, kg: ``1e-6 * max(payload, 1e-3)``.
    """
    return 1e-6 * max(payload, 1e-3)


class ControllerBase:
    """Mixin giving every controller ``step`` over its loop kernels (``self.kernels``)."""

    if TYPE_CHECKING:  # a dataclass field in most laws, a read-only property in others (the AFC)

        @property
        def order(self) -> int:
            """The plant order n the law is built for."""
            ...

    @property
    def kernels(self):  # pragma: no cover - every controller defines it
        raise NotImplementedError

    def parameters(self) -> np.ndarray:  # pragma: no cover - every controller defines it
        raise NotImplementedError

    def basis_parameters(self) -> np.ndarray:
        """Kernel vector of the law's fuzzy basis; a law without one gets this one-element placeholder."""
        return np.zeros(1)

    def work_size(self) -> int:  # pragma: no cover
        raise NotImplementedError

    def init_state(self) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def model_plant(self):
        """The plant model the law evaluates (its ``f``, ``g``), or None when it uses none."""
        return None

    def tunable(self) -> dict[str, float]:
        """Field -> value of every float field a search space may tune (a law may add a derived one)."""
        law: Any = self  # every law is a frozen dataclass
        return {
            f.name: getattr(law, f.name)
            for f in dataclasses.fields(law)
            if f.init and isinstance(getattr(law, f.name), float)
        }

    def layout(self) -> tuple:
        """What runs of this law in one kernel call must share besides the array sizes (a batch groups by it)."""
        return ()

    def step(self, x, reference, state, *, sample_time: float, input_limits=(-np.inf, np.inf), payload=None):
        """One sample of the control law.

        Parameters
        ----------
        x : array, shape (n,)
            Measured state (plant units).
        reference : array, shape (n + 1,)
            ``(y_r, y_r', ..., y_r^(n))``.
        state : array
            Controller state from :meth:`init_state` or a previous step (not modified).
        sample_time : float
            Ts, s: the adaptation is integrated over it.
        input_limits : (float, float)
            Actuator limits; the adaptation uses the saturated input.
        payload : float or None
            The true payload, kg, for laws that are told it (an oracle); default the model plant's
            ``default_payload``.

        Returns
        -------
        u : float
            Applied (saturated) input, plant input units.
        new_state : ndarray
            Controller state after the sample.
        """
        K = self.kernels
        cp = self.parameters()
        bp = self.basis_parameters()
        cs = np.array(state, dtype=float, copy=True)
        work = np.zeros(self.work_size())
        xm = np.ascontiguousarray(np.asarray(x, dtype=float).reshape(-1))
        ref = np.ascontiguousarray(np.asarray(reference, dtype=float).reshape(-1))
        order = self.order
        if xm.size != order or ref.size != order + 1:
            raise ValueError(
                f"x has {xm.size} and reference {ref.size} entries; allowed: {order} "
                f"and {order + 1} for this order-{order} controller"
            )
        model = np.zeros(MODEL_ROWS)
        plant = self.model_plant()
        if plant is not None:
            m_true = plant.default_payload if payload is None else float(payload)
            m = float(K.model_payload(cp, cs, m_true, 0, 1))
            model[:] = model_rows(plant, xm, m)
        u_cmd = np.empty(1)
        sums = np.empty(max(len(K.SCRATCH_ROWS), 1))
        K.command(cp, bp, cs, work, sums, xm, ref, model, u_cmd, 1, order)
        u = min(max(float(u_cmd[0]), input_limits[0]), input_limits[1])
        K.update(cp, cs, work, sums, xm, ref, model, np.array([u]), float(sample_time), 1, order)
        return float(u), cs


def model_rows(plant, x, payload: float) -> np.ndarray:
    """``(f, g, df/dm, dg/dm)`` of ``plant`` at state ``x`` and ``payload`` (kg), as the loop computes them."""
    dm = model_step(payload)
    f, g = plant.f(x, payload), plant.g(x, payload)
    f2, g2 = plant.f(x, payload + dm), plant.g(x, payload + dm)
    return np.array([f, g, (f2 - f) / dm, (g2 - g) / dm])
