"""Online evaluation of goal policies under the same cost model as the data: the rollout loop.

A policy is anything with ``act(observation (N, obs_dim), desired_goal (N, goal_dim))``
returning actions in [-1, 1] (the scripted experts and the learned models alike). Models
that also expose ``potential(observation)`` get Lyapunov-break counts, and those with
``distance(observation, desired_goal)`` get the quasimetric-fidelity diagnostic.

Episodes run in a gymnasium vector env (SyncVectorEnv or AsyncVectorEnv, by default the one
measured faster for the env: see DEFAULT_VECTOR_MODE) with autoreset disabled: each
sub-env takes the next queued episode as soon as its current one ends, and every episode
has its own seed, so results do not depend on the number or kind of envs. With
``workers`` > 1 the episodes are split over forked processes, each with its own copy of the
policy and of the in-process vector env (``workers``). The policies are in ``policies``,
the result records in ``results``, the vector envs in ``vector_envs``.
"""

from __future__ import annotations

import contextlib
import inspect
import math
import sys
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.context import EvalContext, build_context
from qprl_offline.evaluation.policies import RandomPolicy, as_eval_policy, policy_name
from qprl_offline.evaluation.results import (
    EpisodeRecord,
    EvalResult,
    ReferenceScores,
)
from qprl_offline.evaluation.vector_envs import (
    DEFAULT_NUM_ENVS,
    DEFAULT_VECTOR_MODE,
    make_vector_env,
)
from qprl_offline.evaluation.workers import (
    add_counters,
    choose_workers,
    policy_counters,
    run_in_workers,
)
from qprl_offline.families.base import Protocol, Scenario, Task
from qprl_offline.families.protocols import random_goal_tasks
from qprl_offline.models.actions import ActionSpace


@dataclass(frozen=True)
class EpisodeSpec:
    task: Task
    mode: str
    episode: int
    seed: int


def episode_specs(
    protocol: Protocol, episodes: int | None = None, random_goals: int | None = None
) -> list[EpisodeSpec]:
    """The episodes a protocol asks for, in a fixed order with fixed seeds."""
    per_task = protocol.episodes_per_task if episodes is None else int(episodes)
    specs = [
        EpisodeSpec(task, "task", k, protocol.task_seed(i, k))
        for i, task in enumerate(protocol.tasks)
        for k in range(per_task)
    ]
    for k, task in enumerate(random_goal_tasks(protocol, random_goals)):
        specs.append(EpisodeSpec(task, "random", k, protocol.random_seed(k)))
    return specs


def _capability(policy: Any, name: str) -> Callable[..., Any] | None:
    fn = getattr(policy, name, None)
    return fn if callable(fn) else None


def run_episodes(
    policy: Any,
    specs: Sequence[EpisodeSpec],
    vec: gym.vector.VectorEnv,
    protocol: Protocol,
    scenario: Scenario,
    *,
    lyapunov_eps: float | None = None,
    record_trajectories: bool = True,
    progress: Callable[[int], None] | None = None,
) -> list[EpisodeRecord]:
    """Run every spec once in ``vec``; return records in spec order. The scenario says how
    a sub-env is put on a task and what the optimal cost of the episode is."""
    n = vec.num_envs
    potential = _capability(policy, "potential")
    begin_episodes = _capability(policy, "begin_episodes")
    by_row = begin_episodes is not None and "rows" in inspect.signature(begin_episodes).parameters
    eps_l = protocol.lyapunov_eps if lyapunov_eps is None else float(lyapunov_eps)
    queue = list(enumerate(specs))
    records: list[EpisodeRecord | None] = [None] * len(specs)
    slot: list[dict[str, Any] | None] = [None] * n
    obs = np.zeros((n, *vec.single_observation_space["observation"].shape))
    goal = np.zeros((n, *vec.single_observation_space["desired_goal"].shape))
    space = ActionSpace.from_gym(vec.single_action_space)
    phi = np.zeros(n)
    cost_model = scenario.cost_model
    inside = np.zeros(n, dtype=bool)  # whether each sub-env's current state is in a hazard
    in_processes = isinstance(vec, gym.vector.AsyncVectorEnv)

    park_options = scenario.reset_options(specs[0].task) if specs else None

    def reset(take: np.ndarray, park: np.ndarray) -> None:
        """Reset the ``take`` sub-envs onto the next queued episodes, and ``park`` idle ones
        (no episode left: they rest at a start cell, stepped with zero actions and ignored;
        vector envs step all sub-envs, and a finished one may not be stepped)."""
        mask = take | park
        seeds: list[int | None] = [None] * n
        per_env: list[dict[str, Any] | None] = [None] * n
        for i in np.flatnonzero(take):
            k, spec = queue.pop(0)
            seeds[i] = spec.seed
            per_env[i] = scenario.reset_options(spec.task)
            slot[i] = {"k": k, "spec": spec}
        for i in np.flatnonzero(park):
            per_env[i] = park_options
        options: dict[str, Any] = {"per_env": per_env}
        if not mask.all():
            options["reset_mask"] = mask.copy()
        o, _ = vec.reset(seed=seeds, options=options)
        for i in np.flatnonzero(mask):
            obs[i] = o["observation"][i]
            goal[i] = o["desired_goal"][i]
        for i in np.flatnonzero(take):
            st = slot[i]
            assert st is not None
            st.update(cost=0.0, length=0, hazard=0, breaks=0, checks=0, shielded=0,
                      shield_checks=0, success=False,
                      start=o["achieved_goal"][i].copy(), goal=o["desired_goal"][i].copy(),
                      traj=[o["achieved_goal"][i].copy()])
            scenario.prefetch_optimal_cost(st["start"], st["goal"],
                                           radius=protocol.success_threshold,
                                           processes=in_processes)
        if take.any():
            inside[take] = cost_model.hazard(obs[take])
            if begin_episodes is not None and not by_row:
                begin_episodes(goal[take])
        if by_row and mask.any():  # stateful per row (a planner): a parked row starts afresh too
            begin_episodes(goal[mask], rows=np.flatnonzero(mask))
        if potential is not None and take.any():
            phi[take] = np.asarray(potential(obs[take]), dtype=np.float64).reshape(-1)

    def finish(i: int) -> None:
        st = slot[i]
        assert st is not None
        spec: EpisodeSpec = st["spec"]
        success = bool(st["success"])
        c_star = scenario.optimal_cost(st["start"], st["goal"],
                                       radius=protocol.success_threshold)
        records[st["k"]] = EpisodeRecord(
            task=spec.task.name, mode=spec.mode, episode=spec.episode, seed=spec.seed,
            start_cell=spec.task.start, goal_cell=spec.task.goal,
            start_xy=tuple(float(v) for v in st["start"][:2]),
            goal_xy=tuple(float(v) for v in st["goal"][:2]),
            success=success, length=int(st["length"]), cost=float(st["cost"]),
            ret=-float(st["cost"]) + protocol.success_bonus * success,
            optimal_cost=float(c_star), hazard_entries=int(st["hazard"]),
            lyapunov_breaks=int(st["breaks"]), lyapunov_checks=int(st["checks"]),
            shield_interventions=int(st["shielded"]), shield_checks=int(st["shield_checks"]),
            trajectory=np.asarray(st["traj"], dtype=np.float32) if record_trajectories else None,
        )
        slot[i] = None
        if progress is not None:
            progress(1)

    if not queue:
        return []
    first = np.zeros(n, dtype=bool)
    first[: min(n, len(queue))] = True
    reset(first, ~first)  # every sub-env starts fresh, even when the vector env is reused
    while any(s is not None for s in slot):
        active = np.array([s is not None for s in slot])
        # Idle sub-envs (their episode done, none left to start) take a valid dummy action.
        actions = space.to_env(np.zeros((n, space.dim)))
        # A policy that keeps state per row (begin_episodes with rows) sees every sub-env, so
        # that row i of every batch stays sub-env i once idle ones are parked; the others see
        # the active rows alone.
        asked = slice(None) if by_row else active
        a = np.asarray(policy.act(obs[asked], goal[asked]),
                       dtype=np.int64 if space.discrete else np.float64)
        a = a[active] if by_row else a
        actions[active] = a.reshape(actions[active].shape)
        # a shield says which rows of this call it changed
        shielded = getattr(policy, "interventions", None)
        if shielded is not None:
            shielded = shielded[active] if by_row and len(shielded) == n else shielded
            if len(shielded) != int(active.sum()):
                shielded = None
        o, _, terminated, truncated, info = vec.step(
            actions if space.discrete else np.clip(actions, -1.0, 1.0))
        new_obs = o["observation"]
        new_phi = (
            np.asarray(potential(new_obs[active]), dtype=np.float64).reshape(-1)
            if potential is not None else None
        )
        ended = np.asarray(terminated, dtype=bool) | np.asarray(truncated, dtype=bool)
        done = ~active & ended  # a parked sub-env that ended anyway must be parked again
        rows = np.flatnonzero(active)
        step_cost = cost_model.cost(obs[rows], actions[rows], new_obs[rows])
        inside_after = cost_model.hazard(new_obs[rows])
        entered = inside_after & ~inside[rows]  # one violation per entry
        inside[rows] = inside_after
        for j, i in enumerate(rows):
            st = slot[i]
            assert st is not None
            st["cost"] += float(step_cost[j])
            st["hazard"] += int(entered[j])
            st["length"] += 1
            if shielded is not None:
                st["shield_checks"] += 1
                st["shielded"] += int(shielded[j])
            pos = o["achieved_goal"][i]
            st["traj"].append(pos.copy())
            if new_phi is not None:
                st["checks"] += 1
                st["breaks"] += int(new_phi[j] > phi[i] + eps_l)
                phi[i] = new_phi[j]
            reached = float(np.linalg.norm(pos - st["goal"])) <= protocol.success_threshold
            st["success"] = reached
            obs[i] = new_obs[i]
            if reached or bool(ended[i]):
                finish(i)
                done[i] = True
        if done.any():
            take = np.zeros(n, dtype=bool)
            take[np.flatnonzero(done)[: len(queue)]] = True
            if queue or (done & ~take).any():
                reset(take, done & ~take)
    return [r for r in records if r is not None]


@contextlib.contextmanager
def torch_threads(n: int | None) -> Iterator[None]:
    """Run the block with ``n`` torch intra-op threads (None: leave as is), then restore.

    Rollouts feed the policy a handful of rows per step; measured on 2 cores with the env
    processes busy, a small QPRL act() took 0.13 ms on 1 thread and 9.8 ms on 2 (threads
    contend with the envs), so evaluation defaults to 1.
    """
    torch = sys.modules.get("torch")
    if n is None or torch is None:
        yield
        return
    before = torch.get_num_threads()
    torch.set_num_threads(int(n))
    try:
        yield
    finally:
        torch.set_num_threads(before)


def episodes_in_workers(
    policy: Any,
    specs: Sequence[EpisodeSpec],
    workers: int,
    vec: gym.vector.VectorEnv,
    protocol: Protocol,
    scenario: Scenario,
    *,
    lyapunov_eps: float | None = None,
    record_trajectories: bool = True,
    policy_threads: int | None = 1,
    progress: Callable[[int], None] | None = None,
) -> list[EpisodeRecord]:
    """``run_episodes`` with the specs split over ``workers`` forked processes; records in
    spec order. Each worker steps its own copy of the in-process vector env ``vec`` (forked
    with it: the envs are built once, here, as for one process) with its copy of the policy,
    on ``policy_threads`` torch threads (1 where None: the workers share the cores). The
    policy's counters (a planner's or a shield's ``stats``) gain what the copies counted."""
    if isinstance(vec, gym.vector.AsyncVectorEnv):
        raise QPRLError("Evaluation workers step their envs in-process; give them a "
                        "SyncVectorEnv (vector_mode='sync'), not envs in processes.")

    def job(shard: Sequence[EpisodeSpec], tick: Callable[[int], None]
            ) -> tuple[list[EpisodeRecord], list[dict[str, float]]]:
        with torch_threads(policy_threads or 1):
            records = run_episodes(policy, shard, vec, protocol, scenario,
                                   lyapunov_eps=lyapunov_eps,
                                   record_trajectories=record_trajectories, progress=tick)
        return records, policy_counters(policy)

    ordered: list[EpisodeRecord | None] = [None] * len(specs)
    counters = policy_counters(policy)
    for indices, (records, counted) in run_in_workers(job, specs, workers, progress):
        for i, record in zip(indices, records, strict=True):
            ordered[i] = record
        add_counters(counters, counted)
    return [r for r in ordered if r is not None]


# --------------------------------------------------------------------------------------------
# The entry point
# --------------------------------------------------------------------------------------------


def _check_policy_dims(
    policy: Any, vec: gym.vector.VectorEnv, env_id: str, checkpoint: str | None = None
) -> None:
    obs_dim = int(vec.single_observation_space["observation"].shape[0])
    act_dim = ActionSpace.from_gym(vec.single_action_space, f"env {env_id!r}").dim
    goal_dim = int(vec.single_observation_space["desired_goal"].shape[0])
    for attr, env_dim, what in (
        ("obs_dim", obs_dim, "observation"),
        ("action_dim", act_dim, "action"),
        ("goal_dim", goal_dim, "goal"),
    ):
        dim = getattr(policy, attr, None)
        if isinstance(dim, (int, np.integer)) and int(dim) != env_dim:
            source = f"checkpoint {checkpoint!r}" if checkpoint else "the policy"
            raise QPRLError(
                f"Dimension mismatch: {source} ({policy_name(policy)}) expects {what} dim "
                f"{int(dim)}, but env {env_id!r} has {what} dim {env_dim}. Evaluate a model on "
                "the env of the dataset it was trained on."
            )


def evaluate(
    policy: Any,
    context: EvalContext | Protocol,
    cost_model: CostModel | Mapping[str, Any] | None = None,
    *,
    episodes: int | None = None,
    random_goals: int | None = None,
    shield: bool = False,
    num_envs: int = DEFAULT_NUM_ENVS,
    vector_mode: str = DEFAULT_VECTOR_MODE,
    expert: Any | None = None,
    reference: ReferenceScores | None = None,
    env_id: str | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    diagnostics: bool = True,
    record_trajectories: bool = True,
    show_progress: bool = False,
    checkpoint: str | None = None,
    dataset_id: str | None = None,
    vector_env: gym.vector.VectorEnv | None = None,
    policy_threads: int | None = 1,
    workers: int | str = 1,
) -> EvalResult:
    """Run ``policy`` online in an evaluation context and score it (see EvalResult).

    ``context`` is an :class:`EvalContext` (built once and reused: its scenario holds the
    oracle), or a protocol, with ``cost_model`` and the dataset's ``env_id`` /
    ``env_kwargs``, from which a context is built for this call. ``episodes`` /
    ``random_goals`` override the protocol's counts. With ``expert`` (a goal policy) and no
    ``reference``, the expert and a random policy are run first in the same protocol, for
    the normalised return. ``vector_env`` (from ``make_vector_env`` with the context's
    ``eval_env_kwargs()``) is reused and left open, e.g. by a callback that evaluates every
    few thousand steps. ``policy_threads`` is the torch thread count while acting (see
    ``torch_threads``). ``workers`` > 1 (or ``"auto"``: one per core) splits the episodes,
    the expert's and random policy's included, over forked processes that each step a copy
    of the in-process envs (see ``episodes_in_workers``); it excludes async envs.
    """
    own_context = not isinstance(context, EvalContext)
    if own_context:
        if cost_model is None:
            raise QPRLError("evaluate(policy, protocol, cost_model): the cost model is missing.")
        context = build_context(context, cost_model, env_id, env_kwargs)
    elif cost_model is not None or env_id is not None or env_kwargs is not None:
        raise QPRLError("evaluate(policy, context): the context already fixes the cost model "
                        "and the env; do not pass them again.")
    assert isinstance(context, EvalContext)
    try:
        return _evaluate(policy, context.with_counts(episodes, random_goals), shield=shield,
                         num_envs=num_envs, vector_mode=vector_mode, expert=expert,
                         reference=reference, diagnostics=diagnostics,
                         record_trajectories=record_trajectories, show_progress=show_progress,
                         checkpoint=checkpoint, dataset_id=dataset_id, vector_env=vector_env,
                         policy_threads=policy_threads, workers=workers)
    finally:
        if own_context:
            context.close()


def _evaluate(policy: Any, context: EvalContext, *, shield: bool, num_envs: int,
              vector_mode: str, expert: Any | None, reference: ReferenceScores | None,
              diagnostics: bool, record_trajectories: bool, show_progress: bool,
              checkpoint: str | None, dataset_id: str | None,
              vector_env: gym.vector.VectorEnv | None, policy_threads: int | None,
              workers: int | str) -> EvalResult:
    protocol, scenario, env_id = context.protocol, context.scenario, context.env_id
    policy = as_eval_policy(policy, shield)
    specs = episode_specs(protocol)
    if not specs:
        raise QPRLError(
            f"Protocol {protocol.name!r} with episodes_per_task={protocol.episodes_per_task} and "
            f"random_goals={protocol.random_goals} gives no episodes to run."
        )
    n_workers = choose_workers(workers, len(specs))
    if n_workers > 1 and (vector_mode == "async"
                          or isinstance(vector_env, gym.vector.AsyncVectorEnv)):
        raise QPRLError(f"workers={workers!r} steps each worker's envs in-process; it cannot "
                        "also use async envs. Use workers=1 with those.")
    if vector_env is not None:
        vec = vector_env
    else:
        # Each worker gets the envs of its share: no more than it has episodes to run.
        share = -(-len(specs) // n_workers)
        vec = make_vector_env(env_id, context.eval_env_kwargs(),
                              num_envs=max(1, min(num_envs, share)),
                              mode="sync" if n_workers > 1 else vector_mode)

    def run(pol: Any, todo: Sequence[EpisodeSpec], *, record: bool,
            progress: Callable[[int], None] | None = None) -> list[EpisodeRecord]:
        eps_l = getattr(pol, "lyapunov_eps", None)
        if n_workers > 1:
            return episodes_in_workers(
                pol, todo, n_workers, vec, protocol, scenario, lyapunov_eps=eps_l,
                record_trajectories=record, policy_threads=policy_threads, progress=progress)
        with torch_threads(policy_threads):
            return run_episodes(pol, todo, vec, protocol, scenario, lyapunov_eps=eps_l,
                                record_trajectories=record, progress=progress)

    try:
        _check_policy_dims(policy, vec, env_id, checkpoint)
        if reference is None and expert is not None:
            reference = _reference_in(run, ActionSpace.from_gym(vec.single_action_space),
                                      specs, protocol, expert)
        bar = None
        if show_progress:
            from tqdm.auto import tqdm

            bar = tqdm(total=len(specs), desc=f"eval {protocol.name}", unit="ep", leave=False)
        start = time.perf_counter()
        records = run(policy, specs, record=record_trajectories,
                      progress=bar.update if bar is not None else None)
        wall = time.perf_counter() - start
        if bar is not None:
            bar.close()
        diag: dict[str, float] = {}
        if diagnostics:
            obs_dim = int(vec.single_observation_space["observation"].shape[0])
            with torch_threads(policy_threads):
                diag = scenario.diagnostics(policy, obs_dim)
    finally:
        if vector_env is None:
            vec.close()
    steps = sum(r.length for r in records)
    return EvalResult(
        protocol=protocol,
        policy_name=policy_name(policy),
        cost_model=context.cost_model.describe(),
        episodes=records,
        shield=shield,
        env_id=env_id,
        reference=reference,
        diagnostics=diag,
        checkpoint=checkpoint,
        dataset_id=dataset_id,
        timing={
            "wall_s": wall,
            "episodes": float(len(records)),
            "env_steps": float(steps),
            "episodes_per_s": len(records) / wall if wall > 0 else math.nan,
            "steps_per_s": steps / wall if wall > 0 else math.nan,
            "num_envs": float(vec.num_envs),  # per worker where there are several
            # envs stepped in worker processes (AsyncVectorEnv), 1: all in this one
            "processes": float(vec.num_envs if isinstance(vec, gym.vector.AsyncVectorEnv) else 1),
            # processes that ran whole episodes, each with its envs in-process
            "workers": float(n_workers),
        },
    )


def _reference_in(
    run: Callable[..., list[EpisodeRecord]],
    space: ActionSpace,
    specs: Sequence[EpisodeSpec],
    protocol: Protocol,
    expert: Any,
) -> ReferenceScores:
    """The expert's and a random policy's returns on ``specs``, each run by ``run``."""
    runs = {
        "expert": run(expert, specs, record=False),
        "random": run(RandomPolicy(space, seed=protocol.seed), specs, record=False),
    }
    return reference_from_records(runs["random"], runs["expert"], protocol)


def reference_from_records(
    random_records: Sequence[EpisodeRecord],
    expert_records: Sequence[EpisodeRecord],
    protocol: Protocol,
) -> ReferenceScores:
    """Mean returns and successes per task, over fixed tasks, and over random goals."""
    groups: dict[str, Callable[[EpisodeRecord], bool]] = {
        t.name: (lambda e, n=t.name: e.mode == "task" and e.task == n) for t in protocol.tasks
    }
    groups["tasks"] = lambda e: e.mode == "task"
    groups["random"] = lambda e: e.mode == "random"
    out: dict[str, dict[str, float]] = {"r": {}, "e": {}, "rs": {}, "es": {}}
    for key, pick in groups.items():
        rr = [e for e in random_records if pick(e)]
        ee = [e for e in expert_records if pick(e)]
        if rr and ee:
            out["r"][key] = float(np.mean([e.ret for e in rr]))
            out["e"][key] = float(np.mean([e.ret for e in ee]))
            out["rs"][key] = float(np.mean([e.success for e in rr]))
            out["es"][key] = float(np.mean([e.success for e in ee]))
    return ReferenceScores(random=out["r"], expert=out["e"], random_success=out["rs"],
                           expert_success=out["es"])


def measure_reference(
    context: EvalContext,
    expert: Any,
    *,
    num_envs: int = DEFAULT_NUM_ENVS,
    vector_mode: str = DEFAULT_VECTOR_MODE,
) -> ReferenceScores:
    """Expert and random returns in a context, once, for reuse (e.g. by a callback)."""
    specs = episode_specs(context.protocol)
    vec = make_vector_env(context.env_id, context.eval_env_kwargs(),
                          num_envs=max(1, min(num_envs, len(specs))), mode=vector_mode)
    def run(policy: Any, todo: Sequence[EpisodeSpec], *, record: bool) -> list[EpisodeRecord]:
        return run_episodes(policy, todo, vec, context.protocol, context.scenario,
                            record_trajectories=record)

    try:
        return _reference_in(run, ActionSpace.from_gym(vec.single_action_space), specs,
                             context.protocol, expert)
    finally:
        vec.close()
