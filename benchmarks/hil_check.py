"""Hardware-in-the-loop check of what tuning recommends: every V-B law, at the paper's gains and at its tuned gains
(ideal and actuated tuning), 20 s in real time against the simulated servo with the amplifier model, latency, 1 %
frame loss and angle noise, beside the same 20 s simulated on the actuated plant.

Run (tuned gains from ``payloadctl tune`` folders ``<tuned>/paper_vb_<law>`` and ``<tuned>/paper_vb_actuated_<law>``,
each with its ``best.toml``; a missing folder is reported and skipped)::

    for sc in paper_vb paper_vb_actuated; do for law in smc afc pid ct_oracle ct_nominal st_smc adaptive_smc \\
        robust_afc payload_est policy; do payloadctl tune --scenario $sc --controller $law --trials 100 --runs 32 \\
        --seed 0 --out results/tune/${sc}_$law; done; done
    python benchmarks/hil_check.py --tuned results/tune --out results/hil

It writes ``hil.csv`` (one row per law and gain set) and prints a Markdown table. The device: ``servo-sim``'s engine
(``payloadctl.realtime.SimulatedServo``) serving ``paper_vb_actuated``'s plant and amplifier (200 Hz bandwidth,
2000 V/s slew rate), one-way latency ``--latency`` (default 0.2 ms), frame loss ``--loss`` (1 %), Gaussian angle
noise ``--noise`` (2e-4 rad); the host loop at 1 kHz. The simulated column is ``payloadctl.simulate`` of the same
20 s on ``paper_vb_actuated`` (amplifier in the loop; no latency, loss or noise).
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import math
import platform
import time
from pathlib import Path

import payloadctl as pc
from payloadctl import registry
from payloadctl.realtime import LoopConfig, ServoConfig, SimulatedServo, run
from payloadctl.tuning.output import read_best

SCENARIO = "paper_vb_actuated"
GAIN_SETS = ("paper", "ideal", "actuated")  # the scenario's gains; tuned on paper_vb; tuned on paper_vb_actuated


def controller_for(scenario, law: str, gains: str, tuned: Path):
    """The law's instance for a gain set, or None when the tuned gains are missing (with the reason)."""
    base = scenario.controller(law)
    if gains == "paper":
        return base, ""
    folder = tuned / f"{'paper_vb' if gains == 'ideal' else SCENARIO}_{law}" / "best.toml"
    if not folder.is_file():
        return None, f"no {folder}"
    _, _, fields, _ = read_best(folder)
    return dataclasses.replace(base, **fields), str(folder)


def simulated(scenario, controller, duration: float) -> dict:
    """The same run in the simulation: the actuated plant (amplifier in the loop), no latency, loss or noise."""
    r = pc.simulate(scenario.plant, controller, **{**scenario.simulation_kwargs(), "duration": duration})
    return {"iae": r.metrics.iae, "tv": r.metrics.total_variation, "status": r.status.name}


def hil(scenario, law: str, controller, duration: float, args) -> dict:
    """20 s in real time against the simulated servo with the scenario's amplifier, latency, loss and noise."""
    sc = scenario.with_controller(law, controller)
    config = ServoConfig(
        plant=sc.plant, payload=float(sc.payload.values[0]), x0=tuple(sc.x0), latency=args.latency * 1e-3,
        loss=args.loss, noise=args.noise, seed=args.seed, actuator=sc.actuator, sample_time=sc.sample_time,
    )  # fmt: skip
    loop = LoopConfig(rate=1.0 / sc.sample_time, duration=duration, device_timeout=1.0, max_consecutive_overruns=50)
    with SimulatedServo(config) as servo:
        result = run(servo.device(), sc, law, loop)
    t = result.timing
    return {
        "iae": result.metrics.iae,
        "tv": result.metrics.total_variation,
        "outcome": result.outcome.name,
        "missed": t.get("missed", math.nan),
        "no_reply": t.get("no_reply", math.nan),
    }


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--tuned", type=Path, default=Path("results/tune"), help="folder of tune outputs")
    p.add_argument("--out", type=Path, default=Path("results/hil"), help="output folder")
    p.add_argument("--duration", type=float, default=20.0, help="run length, s")
    p.add_argument("--latency", type=float, default=0.2, help="one-way latency, ms")
    p.add_argument("--loss", type=float, default=0.01, help="frame loss probability")
    p.add_argument("--noise", type=float, default=2e-4, help="angle noise, rad")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--laws", default="all", help="all or comma-separated laws")
    p.add_argument("--gains", default=",".join(GAIN_SETS), help="comma-separated gain sets: paper, ideal, actuated")
    args = p.parse_args()
    scenario = registry.scenario(SCENARIO)
    laws = [n for n, _ in scenario.controllers] if args.laws == "all" else args.laws.split(",")
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")), "?")
    print(f"# CPU {cpu}, {platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M')}")
    rows = []
    for law in laws:
        for gains in args.gains.split(","):
            controller, source = controller_for(scenario, law, gains, args.tuned)
            if controller is None:
                print(f"skipped {law} {gains}: {source}")
                continue
            s = simulated(scenario, controller, args.duration)
            h = hil(scenario, law, controller, args.duration, args)
            rows.append({"law": law, "gains": gains, **{f"sim_{k}": v for k, v in s.items()},
                         **{f"hil_{k}": v for k, v in h.items()}})  # fmt: skip
            r = rows[-1]
            print(f"{law:13s} {gains:9s} sim IAE {r['sim_iae']:.4g} ({r['sim_status']}) HIL IAE {r['hil_iae']:.4g} "
                  f"({r['hil_outcome']}, missed {r['hil_missed']}) TV {r['sim_tv']:.4g} / {r['hil_tv']:.4g} V",
                  flush=True)  # fmt: skip
    args.out.mkdir(parents=True, exist_ok=True)
    tmp = args.out / "hil.csv.tmp"
    with open(tmp, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]) if rows else ["law"])
        w.writeheader()
        w.writerows(rows)
    tmp.replace(args.out / "hil.csv")
    head = "| law | gains | sim IAE (rad s) | HIL IAE (rad s) | HIL / sim | sim TV (V) | HIL TV (V) | HIL outcome |"
    print("\n" + head)
    print("|---|---|---|---|---|---|---|---|")
    for r in rows:
        ratio = r["hil_iae"] / r["sim_iae"] if r["sim_iae"] > 0 else math.nan
        print(f"| {r['law']} | {r['gains']} | {r['sim_iae']:.4g} | {r['hil_iae']:.4g} | {ratio:.2f} | "
              f"{r['sim_tv']:.4g} | {r['hil_tv']:.4g} | {r['hil_outcome'].lower()} |")  # fmt: skip


if __name__ == "__main__":
    main()
