"""Command-line interface: ``payloadctl <command>``. Each command lives in its own module of this package.

Every command module defines ``add_parser(subparsers)``, which registers the command and sets
``func(args) -> int``. Bad input anywhere becomes one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import atexit
import importlib
import os
import sys
import threading

COMMANDS = (
    "list",
    "simulate",
    "reproduce",
    "montecarlo",
    "sweep",
    "tune",
    "compare",
    "servo-sim",
    "experiment",
    "identify",
    "train",
)


class UsageError(ValueError):
    """Bad command-line input: printed as one line, exit code 2."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str):  # one line, exit 2, no usage block
        raise UsageError(f"{self.prog}: {message}")


def build_parser() -> argparse.ArgumentParser:
    """The ``payloadctl`` argument parser, one sub-command per module of :data:`COMMANDS` that exists.

    Returns
    -------
    argparse.ArgumentParser
        A parser whose errors raise :class:`UsageError` (one line, exit code 2 in :func:`main`) instead of
        printing a usage block; each sub-command sets ``func(args) -> int``.
    """
    parser = _Parser(prog="payloadctl", description="Adaptive fuzzy and sliding-mode control with varying payload")
    from .. import __version__

    parser.add_argument("--version", action="version", version=f"payloadctl {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        module_name = f"{__name__}.{name.replace('-', '_')}_cmd"  # servo-sim: servo_sim_cmd
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError as exc:  # a command not built yet
            if exc.name != module_name:
                raise
            continue
        module.add_parser(sub)
    return parser


def main(argv=None) -> int:
    """Entry point of the ``payloadctl`` script.

    Parameters
    ----------
    argv : list of str or None
        Arguments after the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        Exit code: 0 on success, 2 for bad input (one line ``payloadctl: error: ...`` on stderr), 130 when
        interrupted.
    """
    try:
        args = build_parser().parse_args(argv)
        return int(args.func(args) or 0)
    except (UsageError, ValueError) as exc:
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"payloadctl: error: {msg}", file=sys.stderr)
        return 2
    except BrokenPipeError:  # output piped into a reader that closed early (e.g. `| head`)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 0
    except OSError as exc:  # a file-system error anywhere: one line naming the file, never a traceback
        where = f" ({exc.filename})" if getattr(exc, "filename", None) else ""
        print(f"payloadctl: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except MemoryError:
        print(
            "payloadctl: error: out of memory; allowed: a smaller run (shorter duration, fewer runs)", file=sys.stderr
        )
        return 2
    except KeyboardInterrupt:
        print("payloadctl: interrupted", file=sys.stderr)
        return 130


def entry() -> None:
    """The ``payloadctl`` script (and ``python -m payloadctl``): :func:`main`, then a quick exit.

    Once the command has returned, its output is flushed and the exit handlers have run, the process ends with
    ``os._exit`` instead of tearing the interpreter down: that teardown frees what numba compiled and loaded,
    0.5 to 0.7 s after a cold ``payloadctl reproduce`` and 0.3 to 0.45 s after a warm one (measured in
    BENCHMARKS.md, "The script's quick exit"), with nothing left to do. The normal exit is taken instead while a
    thread other than a daemon is still running (it joins the thread) and under a profiler or tracer
    (``python -m cProfile -m payloadctl ...`` writes its report after the command). The exit code is
    :func:`main`'s.
    """
    code = main()
    others = any(t.is_alive() and not t.daemon for t in threading.enumerate() if t is not threading.main_thread())
    if others or sys.getprofile() is not None or sys.gettrace() is not None:
        sys.exit(code)
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (OSError, ValueError):  # a closed pipe or stream: nothing more can reach it
            pass
    atexit._run_exitfuncs()
    os._exit(code)


if __name__ == "__main__":  # pragma: no cover
    entry()
