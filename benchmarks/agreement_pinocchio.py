"""Largest differences from Pinocchio of the arm dynamics and regressors, as the identification guide lists them.

(a) The shipped arms: the full regressor against ``computeJointTorqueRegressor`` and ``Y pi`` of a full rigid
    load against Pinocchio's inverse dynamics with the load appended minus without (200 random states).
(b) Arms of the ``example-robot-data`` package read up to a tool link, the other joints held (the list of
    ``tests/test_urdf_real.py``): mass matrix, bias, forward dynamics and full regressor against Pinocchio's
    ``buildReducedModel`` (50 random states).

Usage::

    python benchmarks/agreement_pinocchio.py
"""

from __future__ import annotations

import sys
from importlib import resources
from pathlib import Path

import numpy as np
import pinocchio as pin

from payloadctl import arms
from payloadctl.arms import SerialArm
from payloadctl.arms import regressor as reg

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))
import test_urdf_real as real  # noqa: E402  (its list of arms and its helpers)


def shipped() -> None:
    pi = reg.inertial_parameters(1.7, (0.03, -0.02, 0.05), np.diag([0.02, 0.03, 0.025]))
    m, c, inertia = reg.inertial_from_parameters(pi)
    for name in ("planar_2link", "puma560"):
        arm = getattr(arms, name)(tool_offset=(0.01, 0.02, 0.05))
        with resources.as_file(arms.model_path(name)) as path:
            model = pin.buildModelFromUrdf(str(path))
        loaded = model.copy()
        loaded.inertias[arm.dof] = loaded.inertias[arm.dof] + pin.Inertia(m, arm.tool_offset + c, inertia)
        data, data_loaded = model.createData(), loaded.createData()
        rng = np.random.default_rng(0)
        full = payload = 0.0
        for _ in range(200):
            q, dq, ddq = rng.uniform(-3, 3, arm.dof), rng.uniform(-3, 3, arm.dof), rng.uniform(-8, 8, arm.dof)
            y = pin.computeJointTorqueRegressor(model, data, q, dq, ddq)
            full = max(full, float(np.abs(arm.regressor(q, dq, ddq) - y).max()))
            added = pin.rnea(loaded, data_loaded, q, dq, ddq) - pin.rnea(model, data, q, dq, ddq)
            payload = max(payload, float(np.abs(arm.payload_regressor(q, dq, ddq) @ pi - added).max()))
        print(f"{name}: full regressor {full:.2e}, payload Y pi {payload:.2e} N m")


def descriptions() -> None:
    robots = real._robots()
    for file, tool, lock, beyond in real.ARMS:
        path = robots / file
        arm = SerialArm.from_urdf(path, tool_link=tool, lock=lock, lock_beyond_tool=beyond)
        whole = pin.buildModelFromUrdf(str(path))
        held = [j for j in range(1, whole.njoints) if whole.names[j] not in arm.joint_names]
        model = pin.buildReducedModel(whole, held, real._pinocchio_q(whole, lock)) if held else whole
        data = model.createData()
        rng = np.random.default_rng(1)
        worst = np.zeros(4)
        for _ in range(50):
            q, dq, tau, ddq = (rng.uniform(-2, 2, arm.dof) for _ in range(4))
            qp = real._pinocchio_q(model, dict(zip(arm.joint_names, q, strict=True)))
            mm = pin.crba(model, data, qp)
            diffs = (
                arm.mass_matrix(q) - (np.triu(mm) + np.triu(mm, 1).T),
                arm.bias(q, dq) - pin.nonLinearEffects(model, data, qp, dq),
                arm.forward_dynamics(q, dq, tau) - pin.aba(model, data, qp, dq, tau - arm.damping * dq),
                arm.regressor(q, dq, ddq) - pin.computeJointTorqueRegressor(model, data, qp, dq, ddq),
            )
            worst = np.maximum(worst, [float(np.abs(d).max()) for d in diffs])
        print(f"{file.split('/')[-1]:22s} {arm.dof} joints, tool {tool}: M {worst[0]:.1e}, bias {worst[1]:.1e}, "
              f"ddq {worst[2]:.1e}, regressor {worst[3]:.1e}")  # fmt: skip


if __name__ == "__main__":
    shipped()
    descriptions()
