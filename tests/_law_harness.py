"""A closed loop in plain Python around one law's kernels, for the tests of the baseline laws.

It does what the simulation loop does for a law module: the model rows f, g, df/dm, dg/dm of the law's model
plant at the payload ``model_payload`` returns (forward difference in m), ``command``, the actuator limits, then
``update`` with the applied input; the plant integrated by RK4 under a zero-order hold.
"""

from __future__ import annotations

import numpy as np


def model_rows(plant, x, m: float) -> np.ndarray:
    """``[f, g, df/dm, dg/dm]`` of ``plant`` at state ``x`` and payload ``m`` (zeros without a plant)."""
    if plant is None:
        return np.zeros(4)
    f, g = plant.f(x, m), plant.g(x, m)
    dm = 1e-6 * max(m, 1e-3)
    return np.array([f, g, (plant.f(x, m + dm) - f) / dm, (plant.g(x, m + dm) - g) / dm])


def law_step(controller, x, ref, state, m_true: float, dt: float, limits=(-np.inf, np.inf)):
    """One sample: ``(u_commanded, u_applied, new_state, work)``."""
    k = controller.kernels
    n = controller.order
    cp, bp = controller.parameters(), controller.basis_parameters()
    cs = np.array(state, dtype=float, copy=True)
    work = np.zeros(controller.work_size())
    sums = np.zeros(len(k.SCRATCH_ROWS))
    xm = np.ascontiguousarray(x, dtype=float)
    r = np.ascontiguousarray(ref, dtype=float)
    m = float(k.model_payload(cp, cs, float(m_true), 0, 1))
    model = model_rows(controller.model_plant(), xm, m)
    u_out = np.empty(1)
    k.command(cp, bp, cs, work, sums, xm, r, model, u_out, 1, n)
    u = min(max(float(u_out[0]), limits[0]), limits[1])
    k.update(cp, cs, work, sums, xm, r, model, np.array([u]), float(dt), 1, n)
    return float(u_out[0]), u, cs, work


def closed_loop(plant, controller, x0, reference, payload, duration, dt, *, substeps=1, disturbance=None, limits=None):
    """Run ``controller`` on ``plant``: ``reference(t)`` -> (y_r, ..., y_r^(n)), ``payload(t)`` -> kg,
    ``disturbance(t)`` -> added to x^(n). Returns a dict of arrays ``t, x, ref, u_cmd, u, state, work``
    (sample k: the state and input at ``t[k]``, the controller state after the sample)."""
    steps = int(round(duration / dt))
    n = plant.order
    lim = (plant.input_min, plant.input_max) if limits is None else limits
    x = np.array(x0, dtype=float)
    cs = controller.init_state()
    out = {name: [] for name in ("t", "x", "ref", "u_cmd", "u", "state", "work")}
    h = dt / substeps
    for k in range(steps):
        t = k * dt
        ref = np.asarray(reference(t), dtype=float)
        m = float(payload(t))
        u_cmd, u, cs, work = law_step(controller, x, ref, cs, m, dt, lim)
        for name, value in zip(out, (t, x.copy(), ref, u_cmd, u, cs.copy(), work.copy()), strict=True):
            out[name].append(value)
        for j in range(substeps):
            s = t + j * h

            def rhs(tt, xx, u=u, m=m):
                dx = plant.derivative(xx, u, m)
                if disturbance is not None:
                    dx[n - 1] += disturbance(tt)
                return dx

            k1 = rhs(s, x)
            k2 = rhs(s + h / 2, x + h / 2 * k1)
            k3 = rhs(s + h / 2, x + h / 2 * k2)
            k4 = rhs(s + h, x + h * k3)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return {name: np.array(values) for name, values in out.items()}
