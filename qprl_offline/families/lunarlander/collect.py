"""LunarLander collection with the noisy heuristic expert: one landing attempt per episode.

Every episode is one env reset with its own seed (stored with it, so ``env.reset(seed=s)``
replays its terrain and push), the env's own random start, and the noisy expert until the
episode ends: terminated on coming to rest (on the pad or not) or on a crash, truncated at
``max_episode_steps`` or where the worker's share of steps runs out (only its last episode).
Observations are LunarGoalEnv's goal dicts; actions are int64 indices (discrete) or float32
[main, lateral] pairs (continuous), as the env took them; rewards are the env's own (the
relabelled datasets replace them with -cost). The step info ``is_success`` (float32, T + 1
rows, row 0 the reset) is the landing test: landed at rest on the pad.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.episodes import EpisodeArrays
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import CollectionJob, Report
from qprl_offline.families.envs import make_expert_env
from qprl_offline.families.lunarlander.expert import LunarLanderExpert
from qprl_offline.families.lunarlander.goal_env import (
    CRASHED,
    LANDED,
    LUNAR_ENTRY,
    LunarGoalEnv,
    lunar_module,
)

_PROGRESS_EVERY = 2000
"""Steps between progress-counter updates in a worker."""


def is_continuous(env_kwargs: Mapping[str, Any]) -> bool:
    """The ``continuous`` env kwarg (False when absent), checked to be a bool."""
    value = env_kwargs.get("continuous", False)
    if not isinstance(value, bool):
        raise QPRLError(f"LunarLander's continuous must be true or false, got {value!r}.")
    return value


def make_lunarlander_env(env_id: str, env_kwargs: Mapping[str, Any],
                         max_episode_steps: int) -> gym.Env:
    """The collection env (goal dicts); refuses ids that are not gymnasium's LunarLander."""
    is_continuous(env_kwargs)
    lunar_module()  # a clear message if Box2D or pygame is missing
    env = make_expert_env(
        env_id, env_kwargs, max_episode_steps, LUNAR_ENTRY,
        "gymnasium's LunarLander; the heuristic expert drives LunarLander-v3 only (with "
        "continuous: true for its continuous actions).",
    )
    return LunarGoalEnv(env)


def run_lunarlander_job(job: CollectionJob, report: Report) -> list[EpisodeArrays]:
    """Collect ``job.steps`` LunarLander steps in one env; deterministic given ``job.seed``."""
    reset_seq, noise_seq = job.seed.spawn(2)
    env = make_lunarlander_env(job.env_id, job.env_kwargs, job.max_episode_steps)
    expert = LunarLanderExpert(job.controller, continuous=is_continuous(job.env_kwargs),
                               rng=np.random.default_rng(noise_seq))
    seeds = np.random.default_rng(reset_seq)
    episodes: list[EpisodeArrays] = []
    done = pending = 0
    while done < job.steps:
        episode = _episode(env, expert, int(seeds.integers(2**31)),
                           min(job.max_episode_steps, job.steps - done))
        episodes.append(episode)
        done += len(episode)
        pending += len(episode)
        if pending >= _PROGRESS_EVERY:
            report(pending)
            pending = 0
    report(pending)
    env.close()
    return episodes


def _episode(env: gym.Env, expert: LunarLanderExpert, seed: int, limit: int) -> EpisodeArrays:
    """One episode of at most ``limit`` steps."""
    obs, info = env.reset(seed=seed)
    rows = {k: [v] for k, v in obs.items()}
    success = [float(info["is_success"])]
    actions, rewards = [], []
    terminated = False
    for _ in range(limit):
        action = expert.act(obs["observation"][None], obs["desired_goal"][None])[0]
        obs, reward, terminated, truncated, info = env.step(action)
        for k, v in obs.items():
            rows[k].append(v)
        actions.append(action)
        rewards.append(float(reward))
        success.append(float(info["is_success"]))
        if terminated or truncated:
            break
    steps = len(actions)
    last = np.zeros(steps, dtype=bool)
    last[-1] = True
    return EpisodeArrays(
        observations={k: np.stack(v) for k, v in rows.items()},
        actions=np.stack(actions),
        rewards=np.asarray(rewards, dtype=np.float64),
        terminations=last & terminated,
        truncations=last & (not terminated),
        infos={"is_success": np.asarray(success, dtype=np.float32)},
        seed=seed,
    )


def lunarlander_statistics(episodes: list[EpisodeArrays]) -> dict[str, Any]:
    """How the episodes ended: on the pad, at rest elsewhere, crashed, or unfinished."""
    final = np.array([ep.observations["observation"][-1] for ep in episodes])  # type: ignore[index]
    success = np.array([bool(ep.infos["is_success"][-1]) for ep in episodes])
    landed, crashed = final[:, LANDED] > 0.5, final[:, CRASHED] > 0.5
    return {
        "goals_reached": int(success.sum()),
        "success_rate": float(success.mean()) if len(success) else 0.0,
        "landed_off_pad": int((landed & ~success).sum()),
        "crashes": int(crashed.sum()),
        "unfinished": int((~landed & ~crashed).sum()),
    }


def description(recipe: Any) -> str:
    """The dataset description of a LunarLander recipe."""
    cfg = recipe.controller
    if recipe.continuous:
        actions, noise = "continuous", f"Gaussian action noise (std {cfg.action_noise_std})"
    else:
        actions, noise = "discrete", f"epsilon-random actions (epsilon {cfg.epsilon})"
    return (
        f"{recipe.resolved_env_id} ({actions} actions) collected with gymnasium's heuristic "
        f"lander plus {noise}: one landing attempt per episode from the env's own random "
        "push, ending on coming to rest or on a crash (or truncated at "
        f"{recipe.max_episode_steps} steps). Observations are the 8-dim state plus landed and "
        "crashed flags; achieved_goal [x, y, landed], desired_goal the pad [0, 0, 1]; step "
        "info is_success = landed at rest on the pad."
    )
