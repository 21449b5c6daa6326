"""The step interface shared by all controllers: state passed in and returned, never kept on the object."""

from __future__ import annotations

import numpy as np

from . import _kernels as k


class ControllerBase:
    """Mixin giving every controller ``init_state`` / ``step`` over the numba kernels."""

    kind: int

    def parameters(self) -> np.ndarray:  # pragma: no cover - every controller defines it
        raise NotImplementedError

    def basis_parameters(self) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def work_size(self) -> int:  # pragma: no cover
        raise NotImplementedError

    def init_state(self) -> np.ndarray:  # pragma: no cover
        raise NotImplementedError

    def nominal(self, x) -> tuple[float, float]:
        """Nominal model ``(f0(x), g0(x))`` used by the law (zeros when unused)."""
        return 0.0, 0.0

    def step(self, x, reference, state, *, sample_time: float, input_limits=(-np.inf, np.inf)):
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

        Returns
        -------
        u : float
            Applied (saturated) input, plant input units.
        new_state : ndarray
            Controller state after the sample.
        """
        cp = self.parameters()
        bp = self.basis_parameters()
        cs = np.array(state, dtype=float, copy=True)
        work = np.zeros(self.work_size())
        xm = np.asarray(x, dtype=float).reshape(-1)
        ref = np.asarray(reference, dtype=float).reshape(-1)
        order = self.order  # type: ignore[attr-defined]
        if xm.size != order or ref.size != order + 1:
            raise ValueError(
                f"x has {xm.size} and reference {ref.size} entries; allowed: {order} "
                f"and {order + 1} for this order-{order} controller"
            )
        f0, g0 = self.nominal(xm)
        # the kernels' flat lane layout with one lane is the plain vectors
        u_cmd = np.empty(1)
        xm, ref = np.ascontiguousarray(xm), np.ascontiguousarray(ref)
        sums = np.empty(k.SUM_ROWS)
        k.command(self.kind, cp, bp, cs, work, sums, xm, ref, np.array([f0]), np.array([g0]), u_cmd, 1, order)
        u = min(max(float(u_cmd[0]), input_limits[0]), input_limits[1])
        k.update(self.kind, cp, cs, work, sums, np.array([u]), float(sample_time), 1, order)
        return float(u), cs
