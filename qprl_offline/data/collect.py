"""Build datasets from recipes: one builder for every env family.

:func:`build_dataset` asks the recipe's family (``qprl_offline.families``) for what differs
between envs (the collection worker, the env, its spec kwargs, the description and the
collection statistics); everything else is shared: failing early on existing outputs and
bad cost configs, splitting the steps over seeded worker processes with one progress bar
(:func:`run_jobs`), writing the Minari dataset with the recipe and provenance in its
``qprl`` metadata, and relabelling it with the recipe's cost models.

``total_steps`` are split over ``num_workers`` spawn-safe processes, each seeded from
``np.random.SeedSequence(seed).spawn(num_workers)``, so the data depends only on
``(seed, num_workers)``, never on timing.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm.auto import tqdm

from qprl_offline.data.recipes import load_recipe
from qprl_offline.data.relabel import relabel_dataset
from qprl_offline.data.storage import ensure_writable, read_qprl_metadata, write_dataset
from qprl_offline.episodes import EpisodeArrays
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import CollectionJob, RecipeBase, Worker
from qprl_offline.families.envs import make_env_spec
from qprl_offline.families.registry import get_family, resolve_cost_model
from qprl_offline.paths import dataset_dir
from qprl_offline.plain import to_plain


@dataclass(frozen=True)
class CollectionResult:
    """Episodes in collection order and what it cost to make them."""

    episodes: list[EpisodeArrays]
    steps: int
    seconds: float

    @property
    def steps_per_second(self) -> float:
        return self.steps / max(self.seconds, 1e-9)


def check_sizes(total_steps: int, num_workers: int) -> None:
    """Refuse an empty collection before any env is made."""
    if total_steps < 1 or num_workers < 1:
        raise QPRLError(
            f"Need total_steps >= 1 and num_workers >= 1, got {total_steps} and {num_workers}."
        )


def make_jobs(
    env_id: str,
    env_kwargs: Mapping[str, Any],
    controller: Any,
    sizes: list[int],
    max_episode_steps: int,
    seed: int,
    num_workers: int,
) -> list[CollectionJob]:
    """One job per entry of ``sizes`` (steps per worker); job i is seeded by
    ``SeedSequence(seed).spawn(num_workers)[i]``."""
    seeds = np.random.SeedSequence(seed).spawn(num_workers)
    return [
        CollectionJob(env_id, dict(env_kwargs), controller, n, max_episode_steps, seeds[i], i)
        for i, n in enumerate(sizes)
    ]


def run_jobs(worker: Worker, jobs: list[CollectionJob], progress: bool = True
             ) -> CollectionResult:
    """Run ``worker`` on every job (in-process for one job, else one process each) behind one
    progress bar; the episodes come back in job order, so timing never changes the data."""
    start = time.perf_counter()
    bar = tqdm(total=sum(j.steps for j in jobs), unit="step", desc="collect",
               disable=not progress, smoothing=0.1)
    try:
        if len(jobs) == 1:
            results = [worker(jobs[0], bar.update)]
        else:
            results = _run_parallel(worker, jobs, bar)
    finally:
        bar.close()
    seconds = time.perf_counter() - start
    episodes = [ep for chunk in results for ep in chunk]
    return CollectionResult(episodes, sum(len(e) for e in episodes), seconds)


_counter: Any = None  # a multiprocessing.Value in workers, set by _init_worker


def _init_worker(counter: Any) -> None:
    global _counter
    _counter = counter
    die_with_parent()


def die_with_parent() -> None:
    """Ask Linux to SIGTERM this process when its parent dies, so a ``kill -9`` of a
    ``--workers 2`` build does not leave collection workers running (a no-op elsewhere)."""
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    try:
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        return
    if os.getppid() == 1:  # the parent died before the request took effect
        os._exit(1)


def _report(n: int) -> None:
    if _counter is not None:
        with _counter.get_lock():
            _counter.value += n


def _call_worker(worker: Worker, job: CollectionJob) -> list[EpisodeArrays]:
    return worker(job, _report)


def _run_parallel(worker: Worker, jobs: list[CollectionJob], bar: tqdm
                  ) -> list[list[EpisodeArrays]]:
    ctx = mp.get_context("spawn")
    counter = ctx.Value("q", 0)
    with cf.ProcessPoolExecutor(
        max_workers=len(jobs), mp_context=ctx, initializer=_init_worker, initargs=(counter,)
    ) as pool:
        futures = [pool.submit(_call_worker, worker, job) for job in jobs]
        shown = 0
        while not all(f.done() for f in futures):
            cf.wait(futures, timeout=0.5, return_when=cf.FIRST_EXCEPTION)
            value = counter.value
            bar.update(value - shown)
            shown = value
            for f in futures:
                if f.done() and f.exception() is not None:
                    raise f.exception()  # type: ignore[misc]
        bar.update(counter.value - shown)
        return [f.result() for f in futures]


# ----- recipes ------------------------------------------------------------------------------


def build_dataset(
    recipe: RecipeBase | str | Path,
    steps: int | None = None,
    workers: int | None = None,
    force: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Build a recipe's raw dataset (and its relabelled ones); returns ids and timings."""
    if not isinstance(recipe, RecipeBase):
        recipe = load_recipe(recipe)
    family = get_family(recipe.family)
    total = steps if steps is not None else recipe.total_steps
    num_workers = workers if workers is not None else recipe.num_workers
    check_sizes(total, num_workers)
    recipe_dict = recipe.to_dict()
    recipe_dict.update(total_steps=total, num_workers=num_workers)
    cost_models = [resolve_cost_model(e.cost) for e in recipe.relabel]  # fail before collecting
    if not force and _interrupted_relabel(recipe, recipe_dict):
        return _resume_relabel(recipe, cost_models, num_workers, progress)
    for dataset_id in (recipe.dataset_id, *(e.dataset_id for e in recipe.relabel)):
        ensure_writable(dataset_id, force)
    env_id = recipe.resolved_env_id
    env_kwargs = family.env_kwargs(recipe)
    family.register_envs()
    probe = family.collection_env(env_id, env_kwargs, 1)  # fail here, not inside a worker
    observation_space, action_space = probe.observation_space, probe.action_space
    probe.close()
    sizes = family.split(total, num_workers, recipe.max_episode_steps)
    jobs = make_jobs(env_id, env_kwargs, recipe.controller, sizes, recipe.max_episode_steps,
                     recipe.seed, num_workers)
    result = run_jobs(family.worker(), jobs, progress)
    statistics = family.statistics(result.episodes)
    write_dataset(
        recipe.dataset_id,
        result.episodes,
        observation_space=observation_space,
        action_space=action_space,
        env_spec=make_env_spec(env_id, env_kwargs, recipe.max_episode_steps),
        eval_env_spec=make_env_spec(env_id, env_kwargs, recipe.eval_horizon),
        description=f"{family.description(recipe)} {recipe.description}".strip(),
        algorithm_name=family.algorithm_name,
        qprl_metadata={
            "kind": "raw",
            "recipe": recipe_dict,
            "seed": recipe.seed,
            "env_id": env_id,
            "env_kwargs": env_kwargs,
            "collection": {
                "steps_per_second": round(result.steps_per_second, 1),
                "episodes": len(result.episodes),
                **statistics,
            },
        },
        force=force,
        progress=progress,
    )
    jobs = [(m.describe(), e.dataset_id) for e, m in zip(recipe.relabel, cost_models, strict=True)]
    relabelled = _relabel_all(recipe.dataset_id, jobs, num_workers, force, progress)
    return {
        "dataset_id": recipe.dataset_id,
        "relabelled": [e.dataset_id for e in recipe.relabel],
        "relabelled_paths": [str(p) for p in relabelled],
        "episodes": len(result.episodes),
        "steps": result.steps,
        "goals_reached": statistics["goals_reached"],
        "seconds": result.seconds,
        "steps_per_second": result.steps_per_second,
    }


def _interrupted_relabel(recipe: RecipeBase, recipe_dict: Mapping[str, Any]) -> bool:
    """Whether this very recipe's raw dataset exists but some relabelled one does not (a
    build stopped during its relabel stage)."""
    if not dataset_dir(recipe.dataset_id).exists():
        return False
    missing = [e for e in recipe.relabel if not dataset_dir(e.dataset_id).exists()]
    if not missing:
        return False
    try:
        made_by = read_qprl_metadata(recipe.dataset_id).get("recipe")
    except QPRLError:
        return False
    return to_plain(made_by) == to_plain(dict(recipe_dict))


def _resume_relabel(recipe: RecipeBase, cost_models: list[Any], num_workers: int,
                    progress: bool) -> dict[str, Any]:
    """Relabel only what an interrupted build left out; the raw dataset is kept as it is."""
    todo = [(m.describe(), e.dataset_id) for e, m in zip(recipe.relabel, cost_models,
                                                          strict=True)
            if not dataset_dir(e.dataset_id).exists()]
    if progress:
        print(f"{recipe.dataset_id} exists and was built by this recipe; relabelling the "
              f"missing {', '.join(out for _, out in todo)} (no collection).")
    paths = _relabel_all(recipe.dataset_id, todo, num_workers, False, progress)
    summary = read_qprl_metadata(recipe.dataset_id).get("summary") or {}
    return {
        "dataset_id": recipe.dataset_id,
        "relabelled": [e.dataset_id for e in recipe.relabel],
        "relabelled_paths": [str(p) for p in paths],
        "resumed": [out for _, out in todo],
        "episodes": summary.get("episodes"),
        "steps": summary.get("steps"),
        "goals_reached": None,
        "seconds": 0.0,
        "steps_per_second": 0.0,
    }


def _relabel_all(
    src_id: str,
    jobs: list[tuple[dict[str, Any], str]],
    num_workers: int,
    force: bool,
    progress: bool,
) -> list[Path]:
    """Relabel ``src_id`` once per (cost config, output id); in parallel processes if allowed.

    Writing hdf5 is single-threaded, so two relabelled datasets on two cores take the time
    of one. Each job is atomic on its own.
    """
    if num_workers <= 1 or len(jobs) <= 1:
        return [relabel_dataset(src_id, cost, out, force=force, progress=progress)
                for cost, out in jobs]
    ctx = mp.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=min(num_workers, len(jobs)), mp_context=ctx,
                                initializer=die_with_parent) as pool:
        futures = [pool.submit(relabel_dataset, src_id, cost, out, force) for cost, out in jobs]
        bar = tqdm(total=len(futures), unit="dataset", desc="relabel", disable=not progress)
        for _ in cf.as_completed(futures):
            bar.update(1)
        bar.close()
        return [f.result() for f in futures]
