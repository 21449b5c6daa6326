"""The study's store: Optuna's RDB storage on SQLite in ``DIR/study.db``, a folder lock, the fingerprint check.

Only finished trials are written, each in one transaction (:func:`add_finished`), so a kill at any moment leaves
every trial stored whole or not at all; the sampler's internals are never stored (a resume replays the trials).
"""

from __future__ import annotations

import contextlib
import fcntl
import sqlite3
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

STUDY_NAME = "payloadctl-tune"
STORE = "study.db"
_SQLITE_HEADER = b"SQLite format 3\x00"
_OPTUNA_TABLES = ("studies", "study_directions", "study_user_attributes", "trials", "trial_params", "trial_values",
                  "trial_user_attributes", "version_info")  # fmt: skip


@contextlib.contextmanager
def locked(folder: Path) -> Iterator[None]:
    """Hold an exclusive lock on ``folder`` (released by the OS when the process dies, even by SIGKILL)."""
    folder.mkdir(parents=True, exist_ok=True)
    with open(folder / ".lock", "w") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise ValueError(
                f"--out={str(folder)!r} is in use by another tune; allowed: a folder no study runs in"
            ) from None
        yield


def check_store(folder: Path, resume: bool) -> None:
    """Refuse a ``study.db`` that cannot be continued, before any work starts and without changing it.

    Without ``resume`` an existing ``study.db`` is refused. With it, the file must be an SQLite database that is
    whole (``PRAGMA quick_check``), has Optuna's tables and holds the study of ``payloadctl tune``: anything else
    (a text file, truncated bytes, an empty file, another program's database) would be written into by Optuna or
    fail inside it, so it is refused with a one-line ValueError naming the file and what is wrong. The file is only
    read (SQLite read-only mode); the ``-wal``/``-shm`` files SQLite creates for reading are removed again.
    """
    path = folder / STORE
    if not (path.exists() or path.is_symlink()):
        return
    if not resume:
        raise ValueError(
            f"--out={str(folder)!r} already holds a study; allowed: --resume to continue it, or another --out"
        )
    why = _not_a_study(path)
    if why is not None:
        raise ValueError(
            f"{path} is not a payloadctl study database ({why}); allowed: a study.db written by payloadctl tune, "
            "or a new --out folder"
        )


def _not_a_study(path: Path) -> str | None:
    """What makes ``path`` other than a study of ``payloadctl tune``, or None (read-only, see check_store)."""
    if not path.is_file():
        return "it is not a file"
    with open(path, "rb") as fh:
        header = fh.read(len(_SQLITE_HEADER))
    if not header:
        return "file is empty"
    if header != _SQLITE_HEADER:
        return "file is not a database"
    sidecars = [path.with_name(path.name + tail) for tail in ("-wal", "-shm")]
    existed = [p.exists() for p in sidecars]
    try:
        with contextlib.closing(sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True)) as con:
            problem = con.execute("PRAGMA quick_check(1)").fetchone()[0]
            if problem != "ok":  # e.g. "*** in database main ***\nPage 2: btreeInitPage() returns error code 11"
                detail = problem.replace("*** in database main ***", "").split()
                return "database disk image is malformed" + (f": {' '.join(detail)}" if detail else "")
            tables = {name for (name,) in con.execute("SELECT name FROM sqlite_master WHERE type = 'table'")}
            missing = [t for t in _OPTUNA_TABLES if t not in tables]
            if len(missing) == len(_OPTUNA_TABLES):
                return "it has no Optuna tables"
            if missing:
                return f"Optuna tables missing: {', '.join(missing)}"
            (studies,) = con.execute("SELECT COUNT(*) FROM studies WHERE study_name = ?", (STUDY_NAME,)).fetchone()
            if not studies:
                return f"it holds no study named {STUDY_NAME!r}"
    except sqlite3.Error as exc:  # e.g. "file is not a database", "database disk image is malformed"
        return str(exc).splitlines()[0] if str(exc) else type(exc).__name__
    finally:
        for sidecar, was in zip(sidecars, existed, strict=True):
            if not was:  # created by the read-only connection above, holding nothing: not left behind
                with contextlib.suppress(FileNotFoundError):
                    sidecar.unlink()
    return None


def open_store(config, folder: Path, resume: bool, directions: Sequence[Any] = ("minimize",)):
    """The stored study (created when new), after :func:`check_store` and the fingerprint check.

    ``directions`` has one entry per objective (a multi-objective study: :mod:`payloadctl.tuning.pareto`).
    """
    import optuna

    path = folder / STORE
    check_store(folder, resume)
    storage = _storage(path)
    study = optuna.create_study(
        storage=storage, study_name=STUDY_NAME, directions=list(directions), load_if_exists=True
    )
    stored = study.user_attrs.get("config")
    mine = config.fingerprint_data()
    if stored is None:
        if study.get_trials(deepcopy=False):
            raise ValueError(f"--out={str(folder)!r} holds trials without a configuration; allowed: another --out")
        study.set_user_attr("config", mine)
        study.set_user_attr("fingerprint", config.fingerprint())
    elif study.user_attrs.get("fingerprint") != config.fingerprint():
        changed = [f"{k}={stored.get(k)!r} -> {mine[k]!r}" for k in mine if stored.get(k) != mine[k]]
        raise ValueError(
            f"--resume with a changed configuration is refused ({'; '.join(changed) or 'fingerprint'}); allowed: "
            f"the stored study's settings, or another --out"
        )
    return study


def _storage(path: Path):
    """Optuna's RDB storage on SQLite at ``path``, in WAL mode.

    ``synchronous=NORMAL`` with WAL keeps every committed transaction through a kill of this process (SIGKILL
    included); only a crash of the operating system may lose the last ones. A trial is one transaction.
    """
    import optuna
    import sqlalchemy

    storage = optuna.storages.RDBStorage(f"sqlite:///{path}")

    def pragmas(connection, _record) -> None:
        cursor = connection.cursor()
        cursor.execute("PRAGMA journal_mode=WAL")
        cursor.execute("PRAGMA synchronous=NORMAL")
        cursor.close()

    sqlalchemy.event.listen(storage.engine, "connect", pragmas)
    storage.engine.dispose()  # connections opened from now on have the pragmas
    return storage


def add_finished(study, frozen) -> None:
    """Store a finished trial of the in-memory study: gains, cost (or costs), score and constraint values; never
    the sampler's internals."""
    import optuna

    template = optuna.trial.create_trial(
        state=frozen.state,
        values=frozen.values,
        params=frozen.params,
        distributions=frozen.distributions,
        user_attrs=frozen.user_attrs,
        system_attrs={k: x for k, x in frozen.system_attrs.items() if k.startswith("constraints")},
    )
    study.add_trial(template)  # one transaction: stored whole or not at all
