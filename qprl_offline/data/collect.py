"""Build datasets from recipes: the shared builder, and PointMaze collection.

:func:`build_dataset` is one builder for every env family. A :class:`Family` says
what differs between them (the collection worker, the env, its spec kwargs, the
description and the collection statistics); everything else is shared: failing early
on existing outputs and bad cost configs, splitting the steps over seeded worker
processes with one progress bar (:func:`run_jobs`), writing the Minari dataset with
the recipe and provenance in its ``qprl`` metadata, and relabelling it with the
recipe's cost models. FetchPush plugs in from :mod:`qprl_offline.data.fetch_collect`.

PointMaze is collected the D4RL Maze2D way. The env runs as a continuing task
(``continuing_task=True, reset_target=False``), and this module picks goals itself:
uniformly over the free cells other than the ball's own, with the env's xy noise
(``position_noise_range`` times the cell size). A Minari episode is one goal segment,
so ``desired_goal`` is constant in it. It ends with ``terminated=True`` on the step the
goal is reached, or with ``truncated=True`` after ``max_episode_steps``. Then a new goal
is drawn and the next episode starts from the current state: its first observation is
the previous episode's last one, with the new desired goal.

For every family, ``total_steps`` are split over ``num_workers`` spawn-safe processes,
each seeded from ``np.random.SeedSequence(seed).spawn(num_workers)``, so the data
depends only on ``(seed, num_workers)``, never on timing.
"""

from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from tqdm.auto import tqdm

from qprl_offline.data.pointmaze_expert import ExpertConfig, PointMazeExpert
from qprl_offline.data.recipes import (
    FetchPushRecipe,
    PointMazeRecipe,
    Recipe,
    RecipeBase,
    load_recipe,
)
from qprl_offline.data.storage import EpisodeArrays, ensure_writable, make_env_spec, write_dataset
from qprl_offline.errors import QPRLError
from qprl_offline.maze import MazeGeometry

SUCCESS_RADIUS = 0.45
"""gymnasium-robotics PointMaze's goal radius (info['success'])."""
_POINTMAZE_ENTRY = "gymnasium_robotics.envs.maze.point_maze:PointMazeEnv"
_PROGRESS_EVERY = 2000
"""Steps between progress-counter updates in a worker."""


@dataclass(frozen=True)
class CollectionJob:
    """Everything one worker needs (picklable, so spawned processes can take it)."""

    env_id: str
    env_kwargs: dict[str, Any]
    """Kwargs of the collection env (a PointMaze's maze_map, continuing_task, ...)."""
    controller: Any
    """The family's expert config (ExpertConfig, FetchPushExpertConfig)."""
    steps: int
    max_episode_steps: int
    seed: np.random.SeedSequence
    worker: int


@dataclass(frozen=True)
class CollectionResult:
    """Episodes in collection order and what it cost to make them."""

    episodes: list[EpisodeArrays]
    steps: int
    seconds: float

    @property
    def steps_per_second(self) -> float:
        return self.steps / max(self.seconds, 1e-9)


Report = Callable[[int], None]
"""Progress callback: a worker calls it with the number of steps done since its last call."""
Worker = Callable[[CollectionJob, Report], list[EpisodeArrays]]
"""Collects one job's steps in one env; module-level, so spawned processes can import it."""


@dataclass(frozen=True)
class Family:
    """What one env family plugs into the shared builder (:func:`build_dataset`)."""

    name: str
    """The recipe family it builds (RecipeBase.family)."""
    worker: Worker
    """Collects one job's share."""
    make_env: Callable[[str, Mapping[str, Any], int], gym.Env]
    """(env_id, env_kwargs, max_episode_steps) -> the collection env; refuses env ids of
    other families with a QPRLError."""
    env_kwargs: Callable[[Any], dict[str, Any]]
    """Recipe -> kwargs of the collection env (stored in the dataset's env specs)."""
    split: Callable[[int, int, int], list[int]]
    """(total_steps, num_workers, max_episode_steps) -> steps per worker."""
    statistics: Callable[[list[EpisodeArrays]], dict[str, Any]]
    """Episodes -> collection statistics for the metadata; ``goals_reached`` is required."""
    description: Callable[[Any], str]
    """Recipe -> the dataset description (before the recipe's own description)."""
    algorithm_name: str
    """Minari's ``algorithm_name``."""


def pointmaze_env_kwargs(geometry: MazeGeometry) -> dict[str, Any]:
    """Env kwargs of the collection env: this maze, continuing, goals set by the collector."""
    return {**geometry.env_kwargs(), "continuing_task": True, "reset_target": False}


def make_expert_env(env_id: str, env_kwargs: Mapping[str, Any], max_episode_steps: int,
                    entry_point: str, refusal: str) -> gym.Env:
    """The collection env, refused with ``refusal`` unless its entry point is the one the
    family's scripted expert drives."""
    spec = make_env_spec(env_id, env_kwargs, max_episode_steps)
    if spec.entry_point != entry_point:
        raise QPRLError(f"Env {env_id!r} is not {refusal}")
    return gym.make(spec)


def _make_env(env_id: str, env_kwargs: Mapping[str, Any], max_episode_steps: int) -> gym.Env:
    return make_expert_env(
        env_id, env_kwargs, max_episode_steps, _POINTMAZE_ENTRY,
        "a PointMaze env; the scripted expert drives gymnasium-robotics PointMaze only "
        "(e.g. PointMaze_UMaze-v3).",
    )


def run_job(job: CollectionJob, report: Report) -> list[EpisodeArrays]:
    """Collect ``job.steps`` PointMaze steps in one env; deterministic given ``job.seed``."""
    geometry = MazeGeometry.from_map(job.env_kwargs["maze_map"])
    reset_seq, noise_seq, goal_seq = job.seed.spawn(3)
    env = _make_env(job.env_id, job.env_kwargs, job.steps + 1)  # TimeLimit never fires
    maze_env = env.unwrapped
    expert = PointMazeExpert(geometry, job.controller, rng=np.random.default_rng(noise_seq))
    goal_rng = np.random.default_rng(goal_seq)
    free = geometry.free_cells()
    noise_range = float(maze_env.position_noise_range) * geometry.scaling

    def new_goal(pos: np.ndarray) -> np.ndarray:
        here = geometry.xy_to_cell(pos)
        while True:
            cell = free[goal_rng.integers(len(free))]
            if np.array_equal(cell, here):
                continue
            goal = geometry.cell_to_xy(cell) + goal_rng.uniform(-noise_range, noise_range, 2)
            if np.linalg.norm(goal - pos) > 0.5 * geometry.scaling:
                return goal

    # The first episode keeps the env's own reset goal, so reset(seed=first_seed) replays it.
    first_seed: int | None = int(reset_seq.generate_state(1)[0])
    obs, info = env.reset(seed=first_seed)
    goal = np.asarray(obs["desired_goal"], dtype=np.float64).copy()
    episodes: list[EpisodeArrays] = []
    rows: list[np.ndarray] = [obs["observation"].copy()]
    actions: list[np.ndarray] = []
    rewards: list[float] = []
    success: list[bool] = [bool(info["success"])]
    pending = 0
    for t in range(job.steps):
        action = expert.act(obs["observation"][None], goal[None])[0].astype(np.float32)
        obs, reward, _, _, info = env.step(action)
        rows.append(obs["observation"].copy())
        actions.append(action)
        rewards.append(float(reward))
        success.append(bool(info["success"]))
        pending += 1
        if pending >= _PROGRESS_EVERY:
            report(pending)
            pending = 0
        reached = bool(info["success"])
        last = t == job.steps - 1
        if reached or len(actions) >= job.max_episode_steps or last:
            episodes.append(_episode(rows, goal, actions, rewards, success, reached, first_seed))
            first_seed = None
            if last:
                break
            goal = new_goal(obs["achieved_goal"])
            maze_env.goal = goal.copy()
            maze_env.update_target_site_pos()
            dist = np.linalg.norm(obs["achieved_goal"] - goal)
            rows, actions, rewards = [rows[-1]], [], []
            success = [bool(dist <= SUCCESS_RADIUS)]
    report(pending)
    env.close()
    return episodes


def _episode(
    rows: list[np.ndarray],
    goal: np.ndarray,
    actions: list[np.ndarray],
    rewards: list[float],
    success: list[bool],
    reached: bool,
    seed: int | None,
) -> EpisodeArrays:
    obs = np.asarray(rows, dtype=np.float64)
    steps = len(actions)
    terminations = np.zeros(steps, dtype=bool)
    truncations = np.zeros(steps, dtype=bool)
    (terminations if reached else truncations)[-1] = True
    return EpisodeArrays(
        observations={
            "achieved_goal": obs[:, :2].copy(),
            "desired_goal": np.repeat(goal[None].astype(np.float64), len(obs), axis=0),
            "observation": obs,
        },
        actions=np.asarray(actions, dtype=np.float32),
        rewards=np.asarray(rewards, dtype=np.float64),
        terminations=terminations,
        truncations=truncations,
        infos={"success": np.asarray(success, dtype=bool)},
        seed=seed,
    )


def split_steps(total_steps: int, num_workers: int) -> list[int]:
    """Steps per worker: as equal as possible, the first ones take the remainder."""
    base, extra = divmod(total_steps, num_workers)
    return [base + (1 if i < extra else 0) for i in range(num_workers) if base or i < extra]


def collect(
    env_id: str,
    geometry: MazeGeometry,
    controller: ExpertConfig,
    total_steps: int,
    max_episode_steps: int,
    seed: int,
    num_workers: int = 2,
    progress: bool = True,
) -> CollectionResult:
    """Collect ``total_steps`` PointMaze steps over ``num_workers`` processes (in-process
    when 1)."""
    check_sizes(total_steps, num_workers)
    env_kwargs = pointmaze_env_kwargs(geometry)
    _make_env(env_id, env_kwargs, 1).close()  # fail here, not inside a worker
    jobs = make_jobs(env_id, env_kwargs, controller, split_steps(total_steps, num_workers),
                     max_episode_steps, seed, num_workers)
    return run_jobs(run_job, jobs, progress)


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


def _pointmaze_statistics(episodes: list[EpisodeArrays]) -> dict[str, Any]:
    return {"goals_reached": sum(bool(ep.terminations[-1]) for ep in episodes)}


def _pointmaze_description(recipe: PointMazeRecipe) -> str:
    geometry = recipe.geometry
    return (
        f"PointMaze ({geometry.describe_map() if geometry.name else 'custom map'}) collected "
        "the D4RL Maze2D way: a waypoint PD controller over a BFS cell planner with Gaussian "
        "action noise, a continuing task with goal resampling, one episode per goal segment "
        "(terminated when the goal is reached, truncated after max_episode_steps)."
    )


POINTMAZE = Family(
    name=PointMazeRecipe.family,
    worker=run_job,
    make_env=_make_env,
    env_kwargs=lambda recipe: pointmaze_env_kwargs(recipe.geometry),
    split=lambda total, workers, _episode_steps: split_steps(total, workers),
    statistics=_pointmaze_statistics,
    description=_pointmaze_description,
    algorithm_name="qprl-offline PointMazeExpert (waypoint PD, D4RL Maze2D recipe)",
)
"""PointMaze: the D4RL Maze2D collection of this module."""


def family_of(recipe: Recipe) -> Family:
    """The family that builds ``recipe``."""
    if isinstance(recipe, FetchPushRecipe):
        from qprl_offline.data.fetch_collect import FETCHPUSH

        return FETCHPUSH
    return POINTMAZE


# ----- recipes ------------------------------------------------------------------------------


def build_dataset(
    recipe: Recipe | str | Path,
    steps: int | None = None,
    workers: int | None = None,
    force: bool = False,
    progress: bool = True,
) -> dict[str, Any]:
    """Build a recipe's raw dataset (and its relabelled ones); returns ids and timings."""
    from qprl_offline.data.relabel import resolve_cost_model

    if not isinstance(recipe, RecipeBase):
        recipe = load_recipe(recipe)
    family = family_of(recipe)
    total = steps if steps is not None else recipe.total_steps
    num_workers = workers if workers is not None else recipe.num_workers
    check_sizes(total, num_workers)
    for dataset_id in (recipe.dataset_id, *(e.dataset_id for e in recipe.relabel)):
        ensure_writable(dataset_id, force)
    cost_models = [resolve_cost_model(e.cost) for e in recipe.relabel]  # fail before collecting
    env_id = recipe.resolved_env_id
    env_kwargs = family.env_kwargs(recipe)
    probe = family.make_env(env_id, env_kwargs, 1)  # fail here, not inside a worker
    observation_space, action_space = probe.observation_space, probe.action_space
    probe.close()
    sizes = family.split(total, num_workers, recipe.max_episode_steps)
    jobs = make_jobs(env_id, env_kwargs, recipe.controller, sizes, recipe.max_episode_steps,
                     recipe.seed, num_workers)
    result = run_jobs(family.worker, jobs, progress)
    recipe_dict = recipe.to_dict()
    recipe_dict.update(total_steps=total, num_workers=num_workers)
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
    from qprl_offline.data.relabel import relabel_dataset

    if num_workers <= 1 or len(jobs) <= 1:
        return [relabel_dataset(src_id, cost, out, force=force, progress=progress)
                for cost, out in jobs]
    ctx = mp.get_context("spawn")
    with cf.ProcessPoolExecutor(max_workers=min(num_workers, len(jobs)), mp_context=ctx) as pool:
        futures = [pool.submit(relabel_dataset, src_id, cost, out, force) for cost, out in jobs]
        bar = tqdm(total=len(futures), unit="dataset", desc="relabel", disable=not progress)
        for _ in cf.as_completed(futures):
            bar.update(1)
        bar.close()
        return [f.result() for f in futures]
