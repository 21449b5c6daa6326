"""``payloadctl reproduce``: Tables I and III beside the paper's, the claims, the CSVs and the figures."""

from __future__ import annotations

from . import UsageError
from ._common import output_dir


def add_parser(subparsers) -> None:
    """Register ``reproduce``."""
    p = subparsers.add_parser("reproduce", help="reproduce the paper's Tables I, III and Figs. 3, 5, 6")
    p.add_argument("--out", default="results", help="output folder (default: results/)")
    p.set_defaults(func=run)


def _import_plotting() -> None:
    from ..plotting import paper  # noqa: F401


def run(args) -> int:
    """Run both paper scenarios with both controllers, print the tables and claims, write CSVs and figures."""
    from .._io import write_text
    from ..experiments import reproduce

    out = output_dir(args.out)
    from ..scenarios import paper_va, paper_vb
    from ..simulation.warmup import precompile, single

    # a cold first run: each law's loop compiled in its own process, on both cores (a warm run starts none)
    va, vb = paper_va(), paper_vb()
    # (and, while this process waits for the child, the plotting module's imports: matplotlib takes 0.3 s)
    precompile([[single(va, name), single(vb, name)] for name in ("smc", "afc")], meanwhile=_import_plotting)
    rep = reproduce(va, vb)
    print(rep.table1.format())
    print()
    print(rep.table3.format())
    print()
    print("Claims of the paper (Section V):")
    for c in rep.claims:
        print(f"  [{'holds' if c.holds else 'fails'}] {c.statement}: {c.evidence}")
    from ..plotting.paper import paper_figures, save

    try:
        write_text(out / "table1.csv", rep.table1.to_csv())
        write_text(out / "table3.csv", rep.table3.to_csv())
        names = ["table1.csv", "table3.csv"]
        for name, fig in paper_figures(rep).items():
            save(fig, out / name)
            names.append(name)
    except OSError as exc:
        raise UsageError(f"--out={args.out!r} cannot be written: {exc.strerror or exc}") from None
    print(f"\nwrote {', '.join(names)} to {out}/")
    return 0
