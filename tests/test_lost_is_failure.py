"""A lost joint or arm is a failure: default error bounds on one-joint plants and arms, feasibility per cycle."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

import payloadctl as pc
from payloadctl.arms import planar_2link
from payloadctl.arms.control import JOINT_ERROR_BOUND, TOOL_ERROR_FRACTION, ArmController, ArmScenario, simulate_arm
from payloadctl.arms.scenarios import feasible
from payloadctl.controllers import PID
from payloadctl.schedules import Schedule
from user_plants import USER_ARM

ARM = planar_2link()


def test_a_plant_without_bounds_that_spins_away_is_diverged_not_completed():
    """The Delft arm's joint with its angle bounds removed, under the SMC whose gain is read in acceleration units
    (too weak to hold 1.8 kg): it swings round and round. Without a bound it reports a completed run (|e| of
    about 20 rad); the default bound, pi rad, flags it where |e| first exceeds pi."""
    free = dataclasses.replace(USER_ARM, lower=None, upper=None)
    weak = pc.SlidingMode(gain=10 / 226.59)
    kw = dict(duration=20.0, x0=[math.pi / 2, 0.0], setpoint=math.pi / 2, payload=1.8)
    unbounded = pc.simulate(free, weak, max_error=math.inf, **kw)
    assert unbounded.ok and np.nanmax(np.abs(unbounded.e)) > 3 * math.pi  # what the old default reported
    run = pc.simulate(free, weak, **kw)
    assert not run.ok and run.status == 3 and "exceeded max_error = 3.14159" in run.message
    k = int(np.flatnonzero(np.abs(unbounded.e) > math.pi)[0])  # the same run up to there: it stops at that sample
    assert run.message.endswith(f"at t = {unbounded.t[k]:.4f} s")


def test_an_arm_whose_tool_strays_beyond_the_bound_is_diverged():
    """A weak PID holding 6 kg at the tool: the joints sag slowly (less than pi/2 rad), the tool drifts off. The run
    ends at the first sample whose tool error exceeds 30 % of the reach."""
    pid = PID(proportional_gain=60.0, integral_gain=0.0, derivative_gain=12.0, derivative_filter=0.01,
              tracking_time=0.05, initial_integral=0.0)  # fmt: skip
    sc = ArmScenario(arm=ARM, controller=ArmController((pid, pid)), setpoints=(0.0, 0.0),
                     payload=Schedule((0.0, 0.1), (0.0, 6.0)), duration=1.5)  # fmt: skip
    assert sc.max_tool_error == TOOL_ERROR_FRACTION * 0.7 and sc.max_error == JOINT_ERROR_BOUND
    free = simulate_arm(dataclasses.replace(sc, max_tool_error=math.inf))
    assert free.result.status[0] == 0 and np.max(free.tool_error) > 0.21
    assert np.max(np.abs(free.q - free.q_ref)) < JOINT_ERROR_BOUND  # no joint bound trips: the tool's does
    run = simulate_arm(sc)
    k = int(np.flatnonzero(free.tool_error > 0.21)[0])
    assert run.result.status[0] == 3 and run.result.last[0] == k
    assert np.isnan(run.result.tool_max_error[0]) and not run.result.ok[0]


def test_feasibility_holds_the_load_only_where_the_arm_carries_it():
    """A load the arm can hold at its pick and place poses (links vertical) but not stretched out at home: home is
    reached only empty-handed, so the cycle is feasible; held at home, it is not."""
    up = (math.pi / 2, 0.0)  # link 1 vertical, link 2 in line: no gravity torque
    lim = float(ARM.torque_limit[0])
    out = (0.0, 0.0)  # stretched horizontally
    m = next(m for m in np.arange(0.5, 200.0, 0.5) if abs(ARM.bias(np.array(out), np.zeros(2), m)[0]) > lim)
    setpoints = tuple(Schedule((0.0, 1.0, 3.0), (out[j], up[j], out[j])) for j in range(2))
    carried = Schedule((0.0, 1.5, 2.5), (0.0, float(m), 0.0))  # picked up and put down at the vertical pose
    pid = ArmController((PID(),) * 2)
    assert feasible(ArmScenario(arm=ARM, controller=pid, setpoints=setpoints, payload=carried, duration=4.0))
    held_home = Schedule((0.0, 1.5, 3.5), (0.0, float(m), 0.0))  # still held when it is back at home
    assert not feasible(ArmScenario(arm=ARM, controller=pid, setpoints=setpoints, payload=held_home, duration=4.0))
