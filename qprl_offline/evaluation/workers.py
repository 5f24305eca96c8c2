"""Evaluation across cores: the episodes split over forked worker processes.

A vector env in processes (``AsyncVectorEnv``) only moves the env steps off the main
process; the policy, the cost model and the bookkeeping stay in it, and on PointMaze they
are most of a step, so the second core idles (async/sync 0.63x, eval/results/speed/). Here
each worker runs whole episodes instead: it is forked with a copy of the policy, the
scenario and the parent's in-process vector env (nothing is pickled on the way in), steps
that copy over its share of the episodes, and sends back their records and the policy's
counters.

Every episode has its own seed, so a greedy policy gives the same episodes for any number of
workers (up to float rounding: a network's output for one row can differ in its last bits
with the rows batched beside it). A policy that draws random numbers (a shield's candidate
actions, sampled discrete actions, the random floor) draws them per worker from a copy of its
generator: the same numbers for the same worker count, other numbers for another.
"""

from __future__ import annotations

import multiprocessing
import os
from collections.abc import Callable, Sequence
from multiprocessing.connection import Connection, wait
from typing import Any, TypeVar

from qprl_offline.errors import QPRLError

T = TypeVar("T")
S = TypeVar("S")


def usable_cores() -> int:
    """Cores this process may run on (its CPU affinity where the OS has one)."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def can_fork() -> bool:
    return "fork" in multiprocessing.get_all_start_methods()


def choose_workers(workers: int | str, episodes: int) -> int:
    """Worker processes for ``episodes`` episodes: ``auto`` takes one per usable core where
    processes can be forked; a count is kept. Never more workers than episodes, never 0."""
    if workers == "auto":
        count = usable_cores() if can_fork() else 1
    elif isinstance(workers, int) and not isinstance(workers, bool) and workers >= 1:
        count = workers
    else:
        raise QPRLError(f"workers={workers!r}: give a count of at least 1, or 'auto' (one "
                        "per core).")
    return max(1, min(count, int(episodes)))


def policy_counters(policy: Any) -> list[dict[str, float]]:
    """The additive ``stats`` counters of a policy and of the policies it wraps (a shield's
    ``inner``, a planner's ``controller``), outermost first: what ``summary()`` reports."""
    found: list[dict[str, float]] = []
    seen: set[int] = set()
    todo = [policy]
    while todo:
        obj = todo.pop(0)
        if obj is None or id(obj) in seen or not hasattr(obj, "__dict__"):
            continue
        seen.add(id(obj))
        fields = vars(obj)  # not getattr: a shield hands unknown names on to its policy
        if isinstance(fields.get("stats"), dict):
            found.append(fields["stats"])
        todo.extend(fields.get(name) for name in ("inner", "controller"))
    return found


def add_counters(into: Sequence[dict[str, float]], more: Sequence[dict[str, float]]) -> None:
    """Add a worker's counters (``policy_counters`` of its copy) into the parent's."""
    if len(into) != len(more):
        raise QPRLError("A worker's policy reported other counters than the evaluated one.")
    for mine, theirs in zip(into, more, strict=True):
        for key, value in theirs.items():
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                mine[key] = mine.get(key, 0) + value


def _worker(conn: Connection, job: Callable[..., Any], shard: Sequence[Any]) -> None:
    """A worker's whole life: run its shard, report progress and the result, exit."""
    try:
        result = job(shard, lambda n: conn.send(("progress", n)))
        conn.send(("done", result))
    except BaseException as err:  # noqa: BLE001 - the parent reports it, with its type
        conn.send(("error", f"{type(err).__name__}: {err}"))
    finally:
        conn.close()


def run_in_workers(
    job: Callable[[Sequence[T], Callable[[int], None]], S],
    items: Sequence[T],
    workers: int,
    progress: Callable[[int], None] | None = None,
) -> list[tuple[list[int], S]]:
    """Split ``items`` over ``workers`` forked processes (worker w takes items w, w + n, ...,
    so that every worker gets each kind of task) and run ``job(shard, progress)`` in each.
    Returns, per worker, the item indices of its shard and what its job returned. A worker's
    exception stops every worker and is raised here as a QPRLError."""
    if not can_fork():
        raise QPRLError("Evaluation workers are forked processes, and this platform cannot "
                        "fork; evaluate with workers=1 (`--workers 1`).")
    ctx = multiprocessing.get_context("fork")
    shards = [list(range(w, len(items), workers)) for w in range(workers)]
    shards = [s for s in shards if s]
    running: dict[Connection, tuple[int, Any]] = {}
    results: dict[int, S] = {}
    try:
        for w, indices in enumerate(shards):
            receive, send = ctx.Pipe(duplex=False)
            proc = ctx.Process(target=_worker, args=(send, job, [items[i] for i in indices]),
                               name=f"qprl-eval-{w}", daemon=True)
            proc.start()
            send.close()
            running[receive] = (w, proc)
        while running:
            for conn in wait(list(running)):
                w, proc = running[conn]
                try:
                    message = conn.recv()
                except EOFError:
                    proc.join()  # its exit code is known only once it has been reaped
                    message = ("error", f"the process exited with code {proc.exitcode} "
                                        "before it reported")
                if message[0] == "progress":
                    if progress is not None:
                        progress(message[1])
                    continue
                conn.close()
                del running[conn]
                proc.join()
                if message[0] == "error":
                    raise QPRLError(f"Evaluation worker {w} failed: {message[1]}. Rerun with "
                                    "workers=1 (`--workers 1`) to see it in this process.")
                results[w] = message[1]
    finally:
        for conn, (_, proc) in running.items():
            proc.terminate()
            proc.join()
            conn.close()
    return [(shards[w], results[w]) for w in range(len(shards))]


__all__ = [
    "add_counters",
    "can_fork",
    "choose_workers",
    "policy_counters",
    "run_in_workers",
    "usable_cores",
]
