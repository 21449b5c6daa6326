"""``payloadctl sweep SWEEP.toml [--out DIR] [--scheduler ADDRESS] [--resume]``: a resumable, distributable sweep."""

from __future__ import annotations

import re
import sys
from importlib import resources
from pathlib import Path

import numpy as np

from ._common import output_dir

_ADDRESS = re.compile(r"^(tcp|tls|inproc|ucx|ws|wss)://[^\s/:]+(:\d{1,5})?$")


def add_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "sweep",
        help="sweep gains, plant parameters or scenario settings (each point a Monte Carlo batch)",
        description="Run the sweep described by a TOML file into a resumable SQLite store under --out.",
    )
    p.add_argument("file", metavar="SWEEP.toml", help="sweep file, or the name of a packaged example")
    p.add_argument("--out", type=Path, default=None, help="output folder (default: results/sweeps/<name>)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="Dask scheduler, e.g. tcp://host:8786")
    p.add_argument("--resume", action="store_true", help="continue the sweep stored under --out")
    p.add_argument("--threads", type=int, default=None, help="numba threads per batch (default: all; 1 on Dask)")
    p.add_argument("--no-plot", action="store_true", help="do not draw the heat map")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=run)


def examples() -> dict[str, str]:
    """Packaged example sweeps: ``{name: TOML text}``."""
    folder = resources.files("payloadctl") / "examples"
    return {f.name[:-5]: f.read_text() for f in folder.iterdir() if f.name.endswith(".toml")}


def _source(arg: str) -> tuple[str, str]:
    """(text, name) of the sweep file ``arg``, or of the packaged example of that name."""
    path = Path(arg)
    if path.is_file():
        try:
            return path.read_bytes().decode("utf-8"), path.stem
        except UnicodeDecodeError as exc:
            raise ValueError(f"{arg} is not UTF-8 text (byte {exc.start}); allowed: a UTF-8 TOML file") from None
        except OSError as exc:
            raise ValueError(f"cannot read {arg!r}: {exc.strerror}") from None
    known = examples()
    name = path.name[:-5] if path.name.endswith(".toml") else path.name
    if name in known and not path.parent.parts:
        return known[name], name
    raise ValueError(f"no sweep file {arg!r}; allowed: a TOML file, or an example: {', '.join(sorted(known))}")


def run(args) -> int:
    from ..sweep import SweepStore, load_sweep_text, run_sweep

    if args.threads is not None and args.threads < 1:
        raise ValueError(f"--threads={args.threads} is not allowed; allowed: an integer >= 1")
    if args.scheduler is not None and not _ADDRESS.match(args.scheduler):
        raise ValueError(f"--scheduler={args.scheduler!r} is not allowed; allowed: an address like tcp://host:8786")
    text, stem = _source(args.file)
    sweep = load_sweep_text(text, default_name=stem, source=args.file)
    out = output_dir(args.out if args.out is not None else Path("results") / "sweeps" / sweep.name)
    scheduler = args.scheduler
    if scheduler is not None:
        try:
            from distributed import Client
        except ImportError:
            raise ValueError("--scheduler needs dask.distributed; allowed: pip install 'payloadctl[dask]'") from None
        try:
            scheduler = Client(args.scheduler, timeout="20s", set_as_default=False)
        except (OSError, TimeoutError) as exc:
            raise ValueError(f"cannot reach the Dask scheduler {args.scheduler}: {exc}") from None
    try:
        report = run_sweep(
            sweep,
            out,
            resume=args.resume,
            scheduler=scheduler,
            threads=args.threads,
            source=text,
            progress=not args.quiet and sys.stderr.isatty(),
        )
    finally:
        if scheduler is not None:
            scheduler.close()
    print(
        f"sweep {sweep.name}: {sweep.points} points x {sweep.runs} runs in {sweep.chunks} chunks; "
        f"{report.computed} computed, {report.skipped} already stored, {len(report.failed)} failed; "
        f"{report.seconds:.1f} s"
    )
    print(f"store: {report.store}")
    with SweepStore(out) as store:
        table = store.table()
    _print_best(table, sweep)
    for chunk, why in report.failed:
        print(f"payloadctl: chunk {chunk} failed: {why}", file=sys.stderr)
    if not report.complete:
        print(f"payloadctl: {sweep.chunks - report.computed - report.skipped} chunks missing; run again with --resume",
              file=sys.stderr)  # fmt: skip
        return 1
    if not args.no_plot and sweep.sampling == "grid" and len(sweep.axes) == 2:
        from .._io import write_with
        from ..plotting.sweep import sweep_heatmap

        figure = out / "heatmap.png"
        fig = sweep_heatmap(table, sweep)
        write_with(figure, lambda tmp: fig.savefig(tmp, format="png", dpi=120))
        print(f"figure: {figure}")
    return 0


def _print_best(table: dict, sweep) -> None:
    """The point with the lowest median IAE among those with the lowest divergence rate."""
    iae, rate = table.get("iae_median"), table.get("divergence_rate")
    if iae is None or rate is None or not np.isfinite(iae).any():
        return
    order = np.lexsort((np.where(np.isfinite(iae), iae, np.inf), np.nan_to_num(rate, nan=1.0)))
    i = int(order[0])
    where = ", ".join(f"{a.key}={_tick(table[a.key][i])}" for a in sweep.axes)
    print(f"best point {i}: median IAE {iae[i]:.3g} rad, divergence rate {rate[i]:.2f}, at {where}")


def _tick(x) -> str:
    return f"{x:.4g}" if isinstance(x, float) else str(x)
