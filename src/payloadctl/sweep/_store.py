"""The results store of a sweep: one SQLite file under the output folder, written chunk by chunk.

``<out>/sweep.sqlite`` holds three tables: ``meta`` (the normalised configuration, its fingerprint, the package
version), ``chunks`` (one row per finished chunk, with its wall time) and ``points`` (one row per point: index,
chunk, Monte Carlo seed, the swept values and the summary metrics). A chunk's points and its ``chunks`` row are
committed in one transaction, so after a kill at any moment the store holds whole chunks only, and ``point`` is the
primary key, so no point can be stored twice. ``<out>/sweep.json`` (configuration and version) and
``<out>/sweep.toml`` (the file as given) are written beside it, atomically.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import sqlite3
import time
from pathlib import Path

import numpy as np

from .. import __version__
from .._io import atomic_path, write_json, write_text

FILE = "sweep.sqlite"
_FIXED = ("point", "chunk", "seed")


def _q(name: str) -> str:
    """An SQL identifier (column names are validated field paths and metric names, but quote them anyway)."""
    return '"' + name.replace('"', '""') + '"'


def _connect(path: Path) -> sqlite3.Connection:
    con = sqlite3.connect(path, isolation_level=None, timeout=60.0)
    con.execute("PRAGMA synchronous = FULL")
    return con


def _differences(old: dict, new: dict, prefix: str = "") -> list[str]:
    keys = sorted(set(old) | set(new))
    out = []
    for k in keys:
        a, b = old.get(k), new.get(k)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f"{prefix}{k}.")
        elif a != b:
            out.append(f"{prefix}{k}")
    return out


def _write_beside(folder: Path, sweep, source: str | None) -> None:
    """``sweep.json`` (normalised configuration and version) and ``sweep.toml`` (as given) beside the store."""
    write_json(
        folder / "sweep.json", {"payloadctl": __version__, "fingerprint": sweep.fingerprint(), **sweep.to_dict()}
    )
    if source:
        write_text(folder / "sweep.toml", source)


class SweepStore:
    """The SQLite results store of one sweep (see the module docstring for the layout).

    Parameters
    ----------
    folder : str or path
        The sweep's ``--out`` folder, holding ``sweep.sqlite``; use :meth:`open` to create one.
    """

    def __init__(self, folder: str | os.PathLike):
        self.folder = Path(folder)
        self.path = self.folder / FILE
        if not self.path.exists():
            raise ValueError(f"no sweep store at {str(self.path)!r}; allowed: the --out folder of a sweep")
        con = sqlite3.connect(self.path, isolation_level=None, timeout=60.0)
        try:
            con.execute("PRAGMA synchronous = FULL")
            con.execute("SELECT 1 FROM meta LIMIT 1")
        except sqlite3.DatabaseError as exc:
            con.close()
            raise ValueError(
                f"{str(self.path)!r} is not a payloadctl sweep store ({exc}); allowed: another --out"
            ) from None
        self._con = con

    def close(self) -> None:
        self._con.close()

    def __enter__(self) -> SweepStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- creating and checking ---------------------------------------------------------------------------------
    @classmethod
    def open(cls, folder, sweep, resume: bool = False, source: str | None = None) -> SweepStore:
        """The store of ``sweep`` under ``folder``: created if absent, else continued (``resume``) if it matches.

        Raises ValueError if a store exists and ``resume`` is false, or if it was written by another
        configuration or package version.
        """
        folder = Path(folder)
        path = folder / FILE
        config = sweep.to_dict()
        if path.exists():
            if not resume:
                raise ValueError(
                    f"{str(path)!r} already holds a sweep; allowed: --resume to continue it, or another --out"
                )
            store = cls(folder)
            meta = store.meta()
            if meta.get("fingerprint") != sweep.fingerprint():
                store.close()
                diff = _differences(json.loads(meta.get("config", "{}")), config)
                raise ValueError(
                    f"cannot resume {str(path)!r}: its configuration differs in {', '.join(diff) or 'format'}; "
                    "allowed: the same configuration as the stored sweep.json, or another --out"
                )
            if meta.get("version") != __version__:
                store.close()
                raise ValueError(
                    f"cannot resume {str(path)!r}: written by payloadctl {meta.get('version')}, this is "
                    f"{__version__}; allowed: the same version, or another --out"
                )
            _write_beside(folder, sweep, source)
            return store
        folder.mkdir(parents=True, exist_ok=True)
        with atomic_path(path) as tmp:  # a store appears whole, with its configuration, or not at all
            con = _connect(tmp)
            try:
                con.execute("BEGIN")
                con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
                con.execute(
                    "CREATE TABLE chunks (chunk INTEGER PRIMARY KEY, points INTEGER NOT NULL, "
                    "seconds REAL NOT NULL, worker TEXT NOT NULL, finished REAL NOT NULL)"
                )
                axes = "".join(f", {_q(a.key)}" for a in sweep.axes)
                con.execute(
                    f"CREATE TABLE points (point INTEGER PRIMARY KEY, chunk INTEGER NOT NULL, "
                    f"seed INTEGER NOT NULL{axes})"
                )
                meta = {
                    "config": json.dumps(config, sort_keys=True),
                    "fingerprint": sweep.fingerprint(),
                    "version": __version__,
                    "points": str(sweep.points),
                    "chunks": str(sweep.chunks),
                    "created": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
                    "source": source or "",
                }
                con.executemany("INSERT INTO meta VALUES (?, ?)", sorted(meta.items()))
                con.execute("COMMIT")
            finally:
                con.close()
        _write_beside(folder, sweep, source)
        return cls(folder)

    def meta(self) -> dict[str, str]:
        """The ``meta`` table."""
        return dict(self._con.execute("SELECT key, value FROM meta"))

    # -- chunks --------------------------------------------------------------------------------------------------
    def done_chunks(self) -> set[int]:
        """Indices of the chunks already stored."""
        return {c for (c,) in self._con.execute("SELECT chunk FROM chunks")}

    def commit_chunk(self, chunk: int, rows: list[dict], seconds: float = 0.0, worker: str = "") -> bool:
        """Store one chunk's rows in one transaction; False (and nothing written) if it is already stored."""
        con = self._con
        con.execute("BEGIN IMMEDIATE")
        try:
            if con.execute("SELECT 1 FROM chunks WHERE chunk = ?", (chunk,)).fetchone():
                con.execute("ROLLBACK")
                return False
            have = {r[1] for r in con.execute("PRAGMA table_info(points)")}
            for row in rows:
                for name in row:
                    if name not in have:
                        con.execute(f"ALTER TABLE points ADD COLUMN {_q(name)} REAL")
                        have.add(name)
            for row in rows:
                names = list(row)
                con.execute(
                    f"INSERT INTO points ({', '.join(map(_q, names))}) VALUES ({', '.join('?' * len(names))})",
                    [int(x) if isinstance(x, bool) else x for x in row.values()],
                )
            con.execute(
                "INSERT INTO chunks VALUES (?, ?, ?, ?, ?)", (chunk, len(rows), float(seconds), worker, time.time())
            )
            con.execute("COMMIT")
        except BaseException:
            with contextlib.suppress(sqlite3.Error):
                con.execute("ROLLBACK")
            raise
        return True

    def chunk_times(self) -> np.ndarray:
        """Wall time of every stored chunk, s, in chunk order."""
        return np.array([s for (s,) in self._con.execute("SELECT seconds FROM chunks ORDER BY chunk")], float)

    # -- reading -------------------------------------------------------------------------------------------------
    def columns(self) -> list[str]:
        """Column names of the ``points`` table."""
        return [r[1] for r in self._con.execute("PRAGMA table_info(points)")]

    def rows(self) -> list[dict]:
        """Every stored point as a dict, in point order (NaN where SQLite holds NULL)."""
        cur = self._con.execute("SELECT * FROM points ORDER BY point")
        names = [d[0] for d in cur.description]
        return [{k: (math.nan if x is None else x) for k, x in zip(names, r, strict=True)} for r in cur]

    def table(self) -> dict[str, np.ndarray]:
        """Every column of the stored points as an array, in point order."""
        rows = self.rows()
        return {k: np.array([r[k] for r in rows]) for k in self.columns()}

    def __len__(self) -> int:
        return self._con.execute("SELECT COUNT(*) FROM points").fetchone()[0]
