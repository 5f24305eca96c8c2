"""Evaluation workers: how many, how their shards and counters come back, and their errors."""

from __future__ import annotations

from collections.abc import Callable, Sequence

import pytest

from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.workers import (
    add_counters,
    choose_workers,
    policy_counters,
    run_in_workers,
    usable_cores,
)


def test_worker_counts_never_exceed_the_episodes_and_bad_counts_are_named() -> None:
    assert choose_workers(4, 10) == 4 and choose_workers(4, 3) == 3 and choose_workers(1, 0) == 1
    assert choose_workers("auto", 1000) == usable_cores()
    for bad in (0, -2, "two", 1.5, True):
        with pytest.raises(QPRLError, match="at least 1, or 'auto'"):
            choose_workers(bad, 10)  # type: ignore[arg-type]


class Counting:
    def __init__(self, inner: object = None, controller: object = None) -> None:
        self.inner, self.controller = inner, controller
        self.stats = {"steps": 0, "seconds": 0.0, "flag": False}


class Delegating:
    """Hands unknown names on to its policy, as a shield does: its own stats are none."""

    def __init__(self, inner: object) -> None:
        self.inner = inner

    def __getattr__(self, name: str) -> object:
        return getattr(self.inner, name)


def test_counters_are_found_through_wrappers_and_added_up() -> None:
    leaf = Counting()
    policy = Delegating(Counting(inner=None, controller=leaf))
    found = policy_counters(policy)
    assert found == [policy.inner.stats, leaf.stats]  # outermost first; no stats of its own
    add_counters(found, [{"steps": 3, "seconds": 0.5, "flag": True}, {"steps": 2}])
    assert policy.inner.stats == {"steps": 3, "seconds": 0.5, "flag": False}  # bools stay
    assert leaf.stats["steps"] == 2
    with pytest.raises(QPRLError, match="other counters"):
        add_counters(found, [{"steps": 1}])


def squares(shard: Sequence[int], tick: Callable[[int], None]) -> list[int]:
    for _ in shard:
        tick(1)
    return [k * k for k in shard]


def test_items_are_dealt_round_robin_and_come_back_with_their_indices() -> None:
    ticks: list[int] = []
    out = run_in_workers(squares, list(range(7)), 3, ticks.append)
    assert [indices for indices, _ in out] == [[0, 3, 6], [1, 4], [2, 5]]
    assert [values for _, values in out] == [[0, 9, 36], [1, 16], [4, 25]]
    assert sum(ticks) == 7
    assert len(run_in_workers(squares, [5], 4)) == 1  # no empty worker


def fails_on_four(shard: Sequence[int], tick: Callable[[int], None]) -> list[int]:
    if 4 in shard:
        raise ValueError("four is not allowed")
    return list(shard)


def test_a_failing_worker_is_one_clear_error() -> None:
    with pytest.raises(QPRLError, match=r"worker 1 failed: ValueError: four is not allowed"):
        run_in_workers(fails_on_four, list(range(6)), 3)
