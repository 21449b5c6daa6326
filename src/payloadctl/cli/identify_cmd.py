"""``payloadctl identify``: identify the load of an arm scenario from a simulated excitation run.

The scenario's arm carries a rigid box (the scenario's nominal load mass, centre of mass off the tool point, the
inertia of a 0.1 m cube) along an optimised Fourier excitation; the torques are the exact inverse dynamics plus
``--noise`` relative Gaussian noise (:mod:`payloadctl.identification.experiment`). Written into ``--out``
(atomically): ``estimate.json`` (every estimate with its covariance, the truth and the errors),
``estimate.csv`` (one row per parameter), ``residuals.csv`` (the weighted fit's residuals per sample) and
``identification.png``.
"""

from __future__ import annotations

import io
import math

import numpy as np

from . import UsageError
from ._common import json_number, output_dir

COM = (0.02, 0.01, 0.03)
"""Centre of mass of the identified box from the tool point, m (the last link's axes)."""

SIDE = 0.1
"""Side of the identified box, m (a uniform cube: inertia ``m s^2 / 6`` about each axis)."""


def add_parser(subparsers) -> None:
    """Register ``identify``."""
    p = subparsers.add_parser(
        "identify",
        help="identify an arm scenario's load from a simulated excitation run",
        description="Designs a Fourier excitation for the scenario's arm, simulates the joint torques with a "
        "rigid box at the tool (exact inverse dynamics plus noise) and estimates the box by least squares, "
        "weighted least squares and the physically consistent semidefinite program; writes the estimates with "
        "their covariance, the residuals and a figure.",
    )
    p.add_argument("--scenario", required=True, help="arm scenario: two_link_payload or six_joint_payload")
    p.add_argument("--out", default="identify_out", help="output folder (default identify_out)")
    p.add_argument("--noise", type=float, default=0.01, help="relative torque noise (default 0.01: 1 %%)")
    p.add_argument("--seed", type=int, default=0, help="seed of the excitation's start and the noise")
    p.add_argument("--duration", type=float, default=10.0, help="length of the run, s (default 10)")
    p.add_argument("--maxiter", type=int, default=30, help="iterations of the excitation design (default 30)")
    p.set_defaults(func=run)


def _check(args):
    from ..arms.scenarios import CASES

    if args.scenario not in CASES:
        raise UsageError(f"--scenario={args.scenario!r} is not allowed; allowed: {', '.join(CASES)}")
    if not (math.isfinite(args.noise) and 0.0 <= args.noise <= 1.0):
        raise UsageError(f"--noise={args.noise!r} is not allowed; allowed: a number in [0, 1]")
    if args.seed < 0:
        raise UsageError(f"--seed={args.seed!r} is not allowed; allowed: an integer >= 0")
    if not (math.isfinite(args.duration) and 0.5 <= args.duration <= 600.0):
        raise UsageError(f"--duration={args.duration!r} is not allowed; allowed: a number in [0.5, 600] s")
    if args.maxiter < 0:
        raise UsageError(f"--maxiter={args.maxiter!r} is not allowed; allowed: an integer >= 0")
    return CASES[args.scenario]


def _numbers(a) -> list:
    return [json_number(float(x)) for x in np.asarray(a).reshape(-1)]


def _json(case, args, result) -> dict:
    from ..identification.run import PARAMETER_NAMES

    out: dict = {
        "scenario": case.name,
        "parameters": list(PARAMETER_NAMES),
        "parameter_frame": "tool frame: origin at the tool point, axes of the last link; inertia about the origin",
        "units": "kg, kg m, kg m^2",
        "truth": _numbers(result.truth),
        "noise": args.noise,
        "noise_std": _numbers(result.log.sigma),
        "seed": args.seed,
        "duration": args.duration,
        "samples": int(result.log.t.size),
        "excitation": {
            "period": result.design.trajectory.period,
            "q0": _numbers(result.design.trajectory.q0),
            "a": np.asarray(result.design.trajectory.a).tolist(),
            "b": np.asarray(result.design.trajectory.b).tolist(),
            "condition_number": json_number(result.design.condition),
            "start_condition_number": json_number(result.design.start_condition),
        },
        "notes": result.notes,
        "estimates": {},
    }
    for name, est in result.estimates.items():
        mass_error, com_error = result.errors(name)
        out["estimates"][name] = {
            "parameters": _numbers(est.parameters),
            "std": _numbers(est.std),
            "covariance": [_numbers(row) for row in est.covariance],
            "identified": list(est.columns),
            "mass": est.mass,
            "com": _numbers(est.com),
            "mass_error_relative": mass_error,
            "com_error_m": json_number(com_error),
            "residual_std": _numbers(est.sigma),
        }
    return out


def _csv(result) -> str:
    from ..identification.run import PARAMETER_NAMES

    names = list(result.estimates)
    buf = io.StringIO()
    buf.write(",".join(["parameter", "truth", *(f"{n},{n}_std" for n in names)]) + "\n")
    for k, p in enumerate(PARAMETER_NAMES):
        cells = [p, repr(float(result.truth[k]))]
        for n in names:
            cells += [repr(float(result.estimates[n].parameters[k])), repr(float(result.estimates[n].std[k]))]
        buf.write(",".join(cells) + "\n")
    return buf.getvalue()


def _residuals(result, joints) -> str:
    res = result.estimates["wls"].residuals
    buf = io.StringIO()
    buf.write(",".join(["t", *joints]) + "\n")
    np.savetxt(buf, np.column_stack([result.log.t, res]), delimiter=",", fmt="%.9g")
    return buf.getvalue()


def run(args) -> int:
    """Identify, write the files, print one line per estimate."""
    case = _check(args)
    out = output_dir(args.out)
    from .. import _io
    from ..identification.run import identify_tool_load
    from ..plotting.identification import plot_identification
    from ..plotting.paper import save

    arm = case.arm()
    inertia = np.eye(3) * (case.mass * SIDE**2 / 6.0)
    result = identify_tool_load(
        arm, case.mass, COM, inertia, duration=args.duration, noise=args.noise, seed=args.seed, maxiter=args.maxiter
    )
    _io.write_json(out / "estimate.json", _json(case, args, result))
    _io.write_text(out / "estimate.csv", _csv(result))
    _io.write_text(out / "residuals.csv", _residuals(result, arm.joint_names))
    fig = plot_identification(result.log.t, result.tau_p, result.estimates["wls"], joint_names=arm.joint_names)
    save(fig, out / "identification.png")
    for name, est in result.estimates.items():
        mass_error, com_error = result.errors(name)
        print(
            f"{name:10s} m = {est.mass:.5f} kg (true {result.truth[0]:.5f}, error {100 * mass_error:.3f} %), "
            f"centre of mass error {1e3 * com_error:.3f} mm over the identified components {list(est.columns)}"
        )
    for note in result.notes:
        print(note)
    print(f"wrote {out}/estimate.json, estimate.csv, residuals.csv, identification.png")
    return 0
