"""The study's store: Optuna's RDB storage on SQLite in ``DIR/study.db``, a folder lock, the fingerprint check.

Only finished trials are written, each in one transaction (:func:`add_finished`), so a kill at any moment leaves
every trial stored whole or not at all; the sampler's internals are never stored (a resume replays the trials).
"""

from __future__ import annotations

import contextlib
import fcntl
from collections.abc import Iterator
from pathlib import Path

STUDY_NAME = "payloadctl-tune"
STORE = "study.db"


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


def open_store(config, folder: Path, resume: bool):
    """The stored study (created when new), after the fingerprint check."""
    import optuna

    path = folder / STORE
    if path.exists() and not resume:
        raise ValueError(
            f"--out={str(folder)!r} already holds a study; allowed: --resume to continue it, or another --out"
        )
    storage = _storage(path)
    study = optuna.create_study(storage=storage, study_name=STUDY_NAME, direction="minimize", load_if_exists=True)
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
    """Store a finished trial of the in-memory study: gains, cost, score; never the sampler's internals."""
    import optuna

    template = optuna.trial.create_trial(
        state=frozen.state,
        value=frozen.value,
        params=frozen.params,
        distributions=frozen.distributions,
        user_attrs=frozen.user_attrs,
    )
    study.add_trial(template)  # one transaction: stored whole or not at all
