"""FetchPush collection with the scripted pushing expert.

One Minari episode is one env episode: ``env.reset(seed=s)`` then ``max_episode_steps``
steps, truncated at the end (Fetch never terminates). Each episode's reset seed is
stored with it, so ``env.reset(seed=episode_seed)`` replays its start (object and goal).
A share ``random_episode_fraction`` of the episodes, drawn per episode, takes uniform
random (dx, dy, dz) actions instead of the expert's, for coverage; the gripper component
is 0 throughout (it is blocked closed in Push).

Step infos are ``is_success`` (float32, the env's own 0.05 m test) and ``expert`` (bool,
whether the episode's actions came from the expert), each with T + 1 rows: Fetch's reset
returns no info, so row 0 is computed from the reset observation with the env's
``_is_success``.

A worker's share is cut into whole episodes; only its last episode is shorter when the
share is not a multiple of the episode length (see :func:`split_episodes`).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.episodes import EpisodeArrays
from qprl_offline.families.base import CollectionJob, Report, split_steps
from qprl_offline.families.envs import make_expert_env
from qprl_offline.families.fetchpush.expert import FetchPushExpert

FETCHPUSH_ENTRY = "gymnasium_robotics.envs.fetch.push:MujocoFetchPushEnv"
"""Entry point of the MuJoCo FetchPush envs (FetchPush-v4, FetchPushDense-v4)."""
_PROGRESS_EVERY = 2000
"""Steps between progress-counter updates in a worker."""


def make_fetchpush_env(
    env_id: str, env_kwargs: Mapping[str, Any], max_episode_steps: int
) -> gym.Env:
    """The collection env; refuses ids that are not a MuJoCo FetchPush env."""
    return make_expert_env(
        env_id, env_kwargs, max_episode_steps, FETCHPUSH_ENTRY,
        "a FetchPush env; the scripted pushing expert drives gymnasium-robotics FetchPush "
        "only (FetchPush-v4 or FetchPushDense-v4).",
    )


def split_episodes(total_steps: int, num_workers: int, episode_steps: int) -> list[int]:
    """Steps per worker in whole episodes, as equal as possible; the remainder of
    ``total_steps`` (less than one episode) goes to the last worker as a short episode."""
    full, rest = divmod(total_steps, episode_steps)
    sizes = [n * episode_steps for n in split_steps(full, num_workers)] if full else []
    if rest:
        if sizes:
            sizes[-1] += rest
        else:
            sizes = [rest]
    return sizes


def run_fetchpush_job(job: CollectionJob, report: Report) -> list[EpisodeArrays]:
    """Collect ``job.steps`` FetchPush steps in one env; deterministic given ``job.seed``."""
    reset_seq, noise_seq, random_seq = job.seed.spawn(3)
    env = make_fetchpush_env(job.env_id, job.env_kwargs, job.max_episode_steps)
    is_success = env.unwrapped._is_success
    expert = FetchPushExpert(job.controller, rng=np.random.default_rng(noise_seq))
    random_rng = np.random.default_rng(random_seq)
    full, rest = divmod(job.steps, job.max_episode_steps)
    lengths = [job.max_episode_steps] * full + ([rest] if rest else [])
    seeds = reset_seq.generate_state(len(lengths))
    episodes, pending = [], 0
    for length, seed in zip(lengths, seeds, strict=True):
        scripted = bool(random_rng.random() >= job.controller.random_episode_fraction)
        obs, _ = env.reset(seed=int(seed))
        rows = {k: [np.asarray(v, dtype=np.float64)] for k, v in obs.items()}
        success = [float(is_success(obs["achieved_goal"], obs["desired_goal"]))]
        actions, rewards = [], []
        for _ in range(length):
            if scripted:
                action = expert.act(obs["observation"][None], obs["desired_goal"][None])[0]
            else:
                action = np.zeros(4)
                action[:3] = random_rng.uniform(-1.0, 1.0, 3)
            action = action.astype(np.float32)
            obs, reward, _, _, info = env.step(action)
            for k, v in obs.items():
                rows[k].append(np.asarray(v, dtype=np.float64))
            actions.append(action)
            rewards.append(float(reward))
            success.append(float(info["is_success"]))
        truncations = np.zeros(length, dtype=bool)
        truncations[-1] = True
        episodes.append(EpisodeArrays(
            observations={k: np.stack(v) for k, v in rows.items()},
            actions=np.stack(actions),
            rewards=np.asarray(rewards, dtype=np.float64),
            terminations=np.zeros(length, dtype=bool),
            truncations=truncations,
            infos={"is_success": np.asarray(success, dtype=np.float32),
                   "expert": np.full(length + 1, scripted)},
            seed=int(seed),
        ))
        pending += length
        if pending >= _PROGRESS_EVERY:
            report(pending)
            pending = 0
    report(pending)
    env.close()
    return episodes


def fetchpush_statistics(episodes: list[EpisodeArrays]) -> dict[str, Any]:
    """Episodes successful on their last step, overall and for the expert's episodes."""
    final = np.array([bool(ep.infos["is_success"][-1]) for ep in episodes])
    expert = np.array([bool(ep.infos["expert"][0]) for ep in episodes])
    n_expert = int(expert.sum())
    return {
        "goals_reached": int(final.sum()),
        "success_rate": float(final.mean()) if len(final) else 0.0,
        "expert_episodes": n_expert,
        "random_episodes": int(len(expert) - n_expert),
        "expert_success_rate": float(final[expert].mean()) if n_expert else 0.0,
    }


def description(recipe: Any) -> str:
    """The dataset description of a FetchPush recipe."""
    cfg = recipe.controller
    return (
        f"{recipe.resolved_env_id} collected with a scripted pushing expert: it lines up "
        "behind the object on the object-goal line (from above), lowers to table height and "
        f"pushes through the goal, with Gaussian action noise (std {cfg.action_noise_std}); "
        f"{cfg.random_episode_fraction:.0%} of the episodes take uniform random actions "
        "instead (step info 'expert' is false there). One episode per env reset, "
        f"{recipe.max_episode_steps} steps, truncated at the end."
    )
