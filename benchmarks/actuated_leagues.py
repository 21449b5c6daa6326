"""The league behind the actuator at three gain sets, side by side: the paper's gains, the gains tuned on the ideal
plant, and those tuned on the actuated plant, each law evaluated on the same random scenarios of the actuated
scenario (``paper_va_actuated``: the ball-screw drive; ``paper_vb_actuated``: the servo amplifier).

Run, after tuning each law on both plants (``payloadctl tune --scenario S --controller LAW --out TUNED/S_LAW`` for
S = ``paper_vb`` and ``paper_vb_actuated``, or the V-A pair)::

    python benchmarks/actuated_leagues.py --plant vb --tuned TUNED --runs 200 --out results/actuated_leagues

The ideal-tuned gains are run on the ideal scenario with the actuated scenario's actuator set on it (``--set
actuator.<field>=...``), so that ``compare --gains`` finds the files tuned on the ideal scenario; the scenarios are
otherwise the same (the actuated one is the ideal one with its actuator; a law's fields that follow the actuator,
MPC's rate limit, follow the one set). Writes each league's folder and prints a
Markdown table: median IAE and failed share per law and gain set.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import subprocess
import sys
from pathlib import Path

from payloadctl import Actuator, registry

PLANTS = {"va": ("paper_va", "paper_va_actuated"), "vb": ("paper_vb", "paper_vb_actuated")}


def actuator_sets(actuated: str) -> list[str]:
    """``--set actuator.<field>=<value>`` for every field of the actuated scenario's actuator that is not the
    ideal actuator's."""
    act, ideal = registry.scenario(actuated).actuator, Actuator()
    names = [f.name for f in dataclasses.fields(act) if getattr(act, f.name) != getattr(ideal, f.name)]
    return [f"actuator.{name}={getattr(act, name)!r}" for name in names]


def compare(scenario: str, gains: str, out: Path, runs: int, seed: int, sets: list[str], laws: str) -> Path:
    argv = [sys.executable, "-m", "payloadctl", "compare", "--scenario", scenario, "--controllers", laws]
    argv += ["--gains", gains, "--runs", str(runs), "--seed", str(seed), "--out", str(out), "--no-figures"]
    argv += ["--format", "csv"]
    for s in sets:
        argv += ["--set", s]
    subprocess.run(argv, check=True)
    return out / "league.csv"


def read(path: Path) -> dict[str, dict]:
    with open(path, newline="") as f:
        return {row["controller"]: row for row in csv.DictReader(f)}


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--plant", choices=sorted(PLANTS), required=True)
    p.add_argument("--tuned", type=Path, required=True, help="folder of tune outputs for both scenarios")
    p.add_argument("--runs", type=int, default=200)
    p.add_argument("--seed", type=int, default=2)
    p.add_argument("--laws", default="all")
    p.add_argument("--out", type=Path, default=Path("results/actuated_leagues"))
    args = p.parse_args()
    ideal, actuated = PLANTS[args.plant]
    out = args.out / args.plant
    leagues = {
        "paper": compare(actuated, "paper", out / "paper", args.runs, args.seed, [], args.laws),
        "ideal-tuned": compare(
            ideal, str(args.tuned), out / "ideal_tuned", args.runs, args.seed, actuator_sets(actuated), args.laws
        ),  # fmt: skip
        "actuated-tuned": compare(
            actuated, str(args.tuned), out / "actuated_tuned", args.runs, args.seed, [], args.laws
        ),  # fmt: skip
    }
    tables = {k: read(v) for k, v in leagues.items()}
    laws = list(tables["paper"])
    print(f"\nBehind the actuator of {actuated}, {args.runs} runs, seed {args.seed}:")
    print("rank: median IAE (rad), median total variation of u, failed share")
    print("\n| law | " + " | ".join(tables) + " |")
    print("|---|" + "---|" * len(tables))
    for law in laws:
        cells = []
        for t in tables.values():
            r = t.get(law)
            if r is None:
                cells.append("-")
                continue
            tv = float(r["total_variation_median"])
            cells.append(f"{r['rank']}: {float(r['median']):.4g}, TV {tv:.4g}, {100 * float(r['failed_rate']):.1f} %")
        print(f"| {law} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
