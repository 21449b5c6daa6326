"""Plants and controllers as python-control ``NonlinearIOSystem`` objects (needs ``control >= 0.10``).

Signal names are chosen so that :func:`control.interconnect` connects a plant and a controller by name:

==============  ==========================================  ==========================================
system          inputs                                      outputs
==============  ==========================================  ==========================================
plant           ``u`` (plant units: m for the arm, V)        ``x[0] .. x[n-1]``: the full state
controller      ``x[0] .. x[n-1]`` (measured state),        ``u``: the saturated input
                ``r[0] .. r[n]`` = ``y_r, y_r', .., y_r^(n)``
==============  ==========================================  ==========================================

The plant's states are ``x[0] .. x[n-1]`` too (rad, rad/s for the arm and the servo); the controller's states
are its adaptive weights ``w_f, w_g`` (AFC, ``2 * rules`` of them) or none (SMC: a static system).

python-control starts every system at the zero state unless told otherwise: give the adaptive controller its
``controller.init_state()`` as initial state (zero weights make ``g_hat = 0``), e.g.
``control.input_output_response(loop, t, r, initial_state=[x0, controller.init_state()])``.

A continuous-time plant cannot be interconnected with a discrete-time controller in python-control; for a
closed loop, sample the plant with ``plant_system(plant, sample_time=Ts)`` (zero-order hold over Ts, the
integrator of :func:`payloadctl.simulate`). The loop then reproduces :func:`payloadctl.simulate` (without
prefilter, sensor noise and disturbances, which python-control's inputs can supply instead).
"""

from __future__ import annotations

import math

import control
import numpy as np

from .. import _validate as v
from ..schedules import Schedule
from . import _hold


def _state_names(n: int) -> list[str]:
    return [f"x[{i}]" for i in range(n)]


def _check_name(name) -> str | None:
    if name is not None and not isinstance(name, str):
        raise ValueError(f"name={name!r} is not allowed; allowed: a string or None")
    return name


def _check_plant(plant) -> int:
    if not all(hasattr(plant, a) for a in ("derivative", "order", "default_payload", "check_payload")):
        raise ValueError(
            f"plant={plant!r} is not allowed; allowed: a payloadctl plant (DelftArm, DelftArmFull, DCServo, "
            "InputAffinePlant)"
        )
    return int(plant.order)


def plant_system(
    plant, payload=None, name: str | None = None, *, sample_time: float | None = None, substeps: int = 1
) -> control.NonlinearIOSystem:
    """A plant as a python-control input/output system with the full state as output.

    Parameters
    ----------
    plant : DelftArm, DelftArmFull, DCServo or InputAffinePlant
        The plant, of order n (DelftArmFull with its micro-actuator torque at zero).
    payload : float, Schedule or None
        Payload m(t), kg: a constant or a piecewise-constant schedule of time (s); default the plant's
        ``default_payload``. A non-positive payload raises.
    name : str or None
        System name (python-control's default when None).
    sample_time : float or None
        None (default): a continuous-time system ``dx/dt = plant.derivative(x, u, m(t))``.
        A number Ts > 0 (s): the sampled plant ``x[k+1] = x(t_k + Ts)`` with u held over the sample, integrated
        by the simulation loop's own plant step (``substeps`` RK4 steps, split at payload switches), with ``dt = Ts``.
    substeps : int
        RK4 steps per sample when ``sample_time`` is given, >= 1.

    Returns
    -------
    control.NonlinearIOSystem
        Input ``u`` (1, plant units: m for the arm, V for the servo; *not* saturated here, the actuator limit
        belongs to the controller), states and outputs ``x[0] .. x[n-1]`` (n, state units: rad, rad/s).
    """
    n = _check_plant(plant)
    schedule = Schedule.coerce("payload", plant.default_payload if payload is None else payload)
    for m in schedule.values:
        plant.check_payload(m)
    names = _state_names(n)
    kwargs = dict(inputs=["u"], outputs=names, states=names, name=_check_name(name))

    def output(t, x, u, params):
        return np.asarray(x, dtype=float)

    if sample_time is None:

        def derivative(t, x, u, params):
            return plant.derivative(x, float(u[0]), float(schedule(t)))

        return control.NonlinearIOSystem(derivative, output, dt=0, **kwargs)

    Ts = v.positive("sample_time", sample_time, "s")
    steps = v.positive_int("substeps", substeps)

    def update(t, x, u, params):
        return _hold(plant, x, float(u[0]), float(t), Ts, steps, schedule)

    return control.NonlinearIOSystem(update, output, dt=Ts, **kwargs)


def _check_limits(input_limits) -> tuple[float, float]:
    if input_limits is None:
        return -math.inf, math.inf
    try:
        lo, hi = (float(b) for b in input_limits)
    except (TypeError, ValueError):
        raise ValueError(
            f"input_limits={input_limits!r} is not allowed; allowed: None or (low, high), two numbers"
        ) from None
    if not lo < hi:
        raise ValueError(f"input_limits={input_limits!r} is not allowed; allowed: None or (low, high) with low < high")
    return lo, hi


def controller_system(
    controller, sample_time: float, input_limits=None, name: str | None = None
) -> control.NonlinearIOSystem:
    """A controller as a discrete-time python-control system, one ``controller.step`` per sample.

    Parameters
    ----------
    controller : control law
        Any of the package's laws (``AdaptiveFuzzy``, ``SlidingMode``, ``PID``, ...): any object with ``order``, ``init_state()`` and ``step(x, reference, state, *, sample_time,
        input_limits)``.
    sample_time : float
        Ts, s, > 0: the system's ``dt`` and the step over which the adaptation is integrated.
    input_limits : (float, float) or None
        Actuator limits ``(low, high)`` in plant units (m for the arm, V for the servo), e.g.
        ``(plant.input_min, plant.input_max)``; None: unlimited.
    name : str or None
        System name (python-control's default when None).

    Returns
    -------
    control.NonlinearIOSystem
        ``dt = sample_time``; inputs ``x[0] .. x[n-1]`` (measured state) and ``r[0] .. r[n]``
        (``y_r, y_r', .., y_r^(n)``, rad, rad/s, ...), 2n + 1 in all; output ``u`` (saturated, plant units);
        states: the controller state, ``w_f[i]`` then ``w_g[i]`` for the adaptive fuzzy controller, none for
        sliding mode (a static system). ``y[k] = step(...)[0]`` and ``w[k+1] = step(...)[1]`` exactly.
        Start it from ``controller.init_state()``, not python-control's default zero state.
    """
    if not all(hasattr(controller, a) for a in ("order", "init_state", "step")):
        raise ValueError(
            f"controller={controller!r} is not allowed; allowed: a payloadctl controller (AdaptiveFuzzy, SlidingMode)"
        )
    Ts = v.positive("sample_time", sample_time, "s")
    limits = _check_limits(input_limits)
    n = int(controller.order)
    size = int(np.asarray(controller.init_state()).size)
    inputs = _state_names(n) + [f"r[{i}]" for i in range(n + 1)]

    def step(x, u):
        return controller.step(u[:n], u[n:], x, sample_time=Ts, input_limits=limits)

    def output(t, x, u, params):
        return np.array([step(x, u)[0]])

    kwargs = dict(inputs=inputs, outputs=["u"], dt=Ts, name=_check_name(name))
    if size == 0:
        return control.NonlinearIOSystem(None, output, **kwargs)

    def update(t, x, u, params):
        return step(x, u)[1]

    if hasattr(controller, "split_state"):  # adaptive fuzzy: [w_f, w_g], one weight of each per rule
        R = size // 2
        states = [f"w_f[{i}]" for i in range(R)] + [f"w_g[{i}]" for i in range(size - R)]
    else:
        states = [f"w[{i}]" for i in range(size)]
    return control.NonlinearIOSystem(update, output, states=states, **kwargs)
