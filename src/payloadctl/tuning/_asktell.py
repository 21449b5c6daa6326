"""The ask/tell pattern of a study: which trials the sampler has been told when it is asked each trial.

A study's trials are *asked in batches and told in trial order*. The first batch is the paper's gains alone (the
enqueued first trial); every later batch has ``batch`` trials, all asked before any of them is told, and told in
trial-number order once each has its result. So before trial ``i`` is asked the sampler has been told exactly
:func:`history` ``(i, batch)`` trials, the first ones, whatever order the results came in, and with the sampler
re-seeded before every ask from ``(seed, trial number)`` the study is a function of its seed and ``batch`` alone.
``batch = 1`` is the sequential study (each trial asked after the previous one was told).

Each trial records ``ask`` (its number) and ``history`` (trials told before it was asked) in its user attributes;
:func:`replay` rebuilds the sampler's in-memory study from the stored trials by repeating that pattern.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from typing import Any

ORDERED = "told_in_order"
"""User attribute of a trial asked in a batch of more than one and told in trial order."""


def history(number: int, batch: int) -> int:
    """Trials told before trial ``number`` is asked, for batches of ``batch`` after the first trial alone."""
    return number if number == 0 else 1 + ((number - 1) // batch) * batch


def batch_end(number: int, batch: int) -> int:
    """One past the last trial of the batch that holds trial ``number``."""
    return 1 if number == 0 else 1 + ((number - 1) // batch + 1) * batch


def asked(memory) -> int:
    """Trials asked so far in the in-memory study (an enqueued trial waiting to be asked is not one)."""
    import optuna

    return sum(t.state != optuna.trial.TrialState.WAITING for t in memory.get_trials(deepcopy=False))


def replayable(stored: Sequence) -> bool:
    """Whether the stored trials were told in trial order (sequentially, or in ordered batches).

    Trials of an older distributed study, told as their results came, are not: their sampler cannot be replayed.
    """
    asks = [t.user_attrs.get("ask") for t in stored]
    seen = [t.user_attrs.get("history") for t in stored]
    if asks != list(range(len(stored))) or any(not isinstance(h, int) for h in seen):
        return False
    if seen == asks:
        return True
    ordered = all(t.user_attrs.get(ORDERED) for t in stored if t.user_attrs.get("history") != t.number)
    steps = all(a <= b for a, b in zip(seen, seen[1:], strict=False))
    return ordered and steps and all(h <= n for h, n in zip(seen, asks, strict=True))


class Pending:
    """Trials asked and not yet told, in trial order: (trial, result or future, already stored)."""

    def __init__(self) -> None:
        self.items: deque = deque()

    def __len__(self) -> int:
        return len(self.items)

    def add(self, trial, result, stored: bool = False) -> None:
        self.items.append((trial, result, stored))

    def tell_first(self, tell: Callable[[Any, dict], Any], persist: Callable[[Any], None]) -> None:
        """Tell the first pending trial its result (waiting for a future), store it unless it already is."""
        trial, result, stored = self.items.popleft()
        frozen = tell(trial, result.result() if hasattr(result, "result") else result)
        if not stored:
            persist(frozen)


def replay(
    stored: Sequence, ask: Callable[[], Any], tell: Callable[[Any, dict], Any], result_of: Callable[[Any], dict]
) -> Pending:
    """Ask the stored trials again in their recorded pattern; those not yet told when the last one was asked.

    Every asked trial must get its stored parameters (else a one-line ValueError); a stored trial is told its
    stored result just before the first trial that had it in its history is asked.
    """
    pending = Pending()
    told = 0
    for frozen in stored:
        while told < frozen.user_attrs["history"]:
            pending.tell_first(tell, lambda _frozen: None)
            told += 1
        trial = ask()
        if trial.params != frozen.params:
            raise ValueError(
                f"stored trial {frozen.number} cannot be replayed (its gains differ from the sampler's: another "
                "Optuna version?); allowed: resume with the Optuna that started the study, or another --out"
            )
        pending.add(trial, result_of(frozen), stored=True)
    return pending


def run(
    memory,
    stored: Sequence,
    total: int,
    batch: int,
    ask: Callable[[], Any],
    tell: Callable[[Any, dict], Any],
    submit: Callable[[Any], Any],
    persist: Callable[[Any], None],
    result_of: Callable[[Any], dict],
) -> None:
    """Replay ``stored`` (when :func:`replayable`), then ask, evaluate and tell until ``total`` trials exist.

    Parameters
    ----------
    memory : optuna.Study
        The sampler's in-memory study (holding nothing yet, or the stored trials as history).
    stored : sequence of FrozenTrial
        The trials already in the store, replayed through ``ask`` and ``tell``; empty when ``memory`` holds them.
    total : int
        Trials the study ends with.
    batch : int
        Trials asked before the first of them is told (see the module docstring), >= 1.
    ask : callable
        ``ask() -> trial``: the next trial, sampler seeded from its number, its ``history`` recorded.
    tell : callable
        ``tell(trial, result) -> FrozenTrial``: the finished trial.
    submit : callable
        ``submit(trial)``: its result, or a future of it (anything with ``result()``).
    persist : callable
        ``persist(frozen)``: store a newly finished trial (called in trial order).
    result_of : callable
        ``result_of(frozen)``: the result of a stored trial, as ``submit`` would give it.
    """
    pending = replay(stored, ask, tell, result_of) if stored else Pending()
    number = asked(memory)
    while number < total:
        while number - len(pending) < history(number, batch):
            pending.tell_first(tell, persist)
        for _ in range(number, min(total, batch_end(number, batch))):
            trial = ask()
            pending.add(trial, submit(trial))
            number += 1
    while len(pending):
        pending.tell_first(tell, persist)
