"""A geared DC-motor joint lifting a load on an arm: a user's own plant, written apart from payloadctl.

The joint carries a load of ``m`` = 0 to 1.5 kg on an arm of ``L`` = 0.3 m; a current amplifier drives the motor
(input ``u`` in A, limited to +-4 A) through a gear, so the joint torque is ``k_t u`` with ``k_t`` = 3.125 N m/A
at the joint; the joint has viscous friction ``b`` and the gear and rotor reflect an inertia ``J0``. An encoder of
4096 counts per revolution measures the angle. With ``x = (angle, velocity)``::

    (J0 + m L^2) x2' = -b x2 - m g L sin(x1) + k_t u

The file is what a user writes: two numba functions, the plant, and a scenario factory that the command line
takes as ``--scenario dc_motor_joint.py:scenario`` (or ``dc_motor_joint:scenario`` with this folder on the path).
"""

from __future__ import annotations

import math

import numba

import payloadctl as pc
from payloadctl.scenarios import MonteCarloRanges, Scenario

ARM_LENGTH = 0.3  # m
TORQUE_CONSTANT = 3.125  # N m/A at the joint (motor constant times gear ratio)
FRICTION = 0.4  # N m s/rad
INERTIA = 0.05  # kg m^2, rotor and gear reflected to the joint
GRAVITY = 9.81  # m/s^2
CURRENT_LIMIT = 4.0  # A
ENCODER = 2 * math.pi / 4096  # rad per count


@numba.njit(cache=True)
def drift(x, m):
    """f(x, m), rad/s^2."""
    return (-FRICTION * x[1] - m * GRAVITY * ARM_LENGTH * math.sin(x[0])) / (INERTIA + m * ARM_LENGTH**2)


@numba.njit(cache=True)
def gain(x, m):
    """g(x, m), rad/s^2 per A."""
    return TORQUE_CONSTANT / (INERTIA + m * ARM_LENGTH**2)


def plant() -> pc.InputAffinePlant:
    """The joint: angle within +-pi rad (a run leaving it is a failure), current within +-4 A, empty by default,
    designed for 0 to 1.5 kg."""
    return pc.InputAffinePlant(
        order=2, f_function=drift, g_function=gain, input_min=-CURRENT_LIMIT, input_max=CURRENT_LIMIT,
        lower=(-math.pi, -50.0), upper=(math.pi, 50.0), default_payload=0.0, payload_range=(0.0, 1.5),
        input_unit="A",
    )  # fmt: skip


def scenario() -> Scenario:
    """Pick and place: empty, 1.5 kg, 0.5 kg, empty, every 5 s; set-points every 10 s; encoder quantisation."""
    joint = plant()
    return Scenario(
        name="dc_motor_joint",
        description="geared DC-motor joint, 0-1.5 kg on 0.3 m, +-4 A, 4096-count encoder",
        plant=joint,
        controllers=pc.laws.controllers_for(joint),
        duration=20.0,
        x0=(0.0, 0.0),
        payload=pc.Schedule.every(5.0, [0.0, 1.5, 0.5, 0.0]),
        setpoint=pc.Schedule.every(10.0, [math.pi / 2, math.pi / 4]),
        quantization=ENCODER,
        ranges=MonteCarloRanges(payload=(0.0, 1.5), setpoint=(-math.pi / 2, math.pi / 2), setpoint_interval=10.0),
    )
