"""GridWorld collection: goal segments of the noisy unit-cost expert, the D4RL way.

One Minari episode is one goal segment, as in PointMaze: the first starts from the env's own
seeded reset (so ``reset(seed=episode_seed)`` replays it), the expert walks to its goal, and
the segment ends with ``terminated=True`` on the step the goal is reached, or with
``truncated=True`` after ``max_episode_steps``. The next segment starts where the agent
stands, with a new goal drawn uniformly from the other free cells: a reset with that cell as
``reset_cell``, so its first observation is the previous segment's last one with the new
desired goal. Step infos are ``success`` (T + 1 rows; row 0 is the reset's, False).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.episodes import EpisodeArrays
from qprl_offline.families.base import CollectionJob, Report
from qprl_offline.families.envs import make_expert_env
from qprl_offline.families.gridworld.costs import unit_cost_model
from qprl_offline.families.gridworld.env import ENTRY_POINT
from qprl_offline.families.gridworld.expert import GridExpert
from qprl_offline.families.gridworld.geometry import GridGeometry
from qprl_offline.families.gridworld.oracle import GridOracle

_PROGRESS_EVERY = 2000
"""Steps between progress-counter updates in a worker."""


def make_collection_env(env_id: str, env_kwargs: Mapping[str, Any], max_episode_steps: int
                        ) -> gym.Env:
    """The collection env; refuses ids that are not the Asymmetric GridWorld."""
    return make_expert_env(
        env_id, env_kwargs, max_episode_steps, ENTRY_POINT,
        "the Asymmetric GridWorld; the scripted GridWorld expert drives "
        "qprl/AsymGridWorld-v0 only.",
    )


def run_job(job: CollectionJob, report: Report) -> list[EpisodeArrays]:
    """Collect ``job.steps`` GridWorld steps in one env; deterministic given ``job.seed``."""
    geometry = GridGeometry.from_map(job.env_kwargs["grid_map"])
    reset_seq, noise_seq, goal_seq = job.seed.spawn(3)
    env = make_collection_env(job.env_id, job.env_kwargs, job.steps + 1)  # TimeLimit never fires
    expert = GridExpert(GridOracle(geometry, unit_cost_model(geometry)), job.controller,
                        rng=np.random.default_rng(noise_seq))
    goal_rng = np.random.default_rng(goal_seq)
    cells = geometry.cells

    seed: int | None = int(reset_seq.generate_state(1)[0])
    obs, _ = env.reset(seed=seed)
    episodes: list[EpisodeArrays] = []
    done, pending = 0, 0
    while done < job.steps:
        rows = {k: [v] for k, v in obs.items()}
        actions: list[int] = []
        success = [False]
        reached = False
        while not reached and len(actions) < min(job.max_episode_steps, job.steps - done):
            action = int(expert.act(obs["observation"][None], obs["desired_goal"][None])[0])
            obs, _, reached, _, info = env.step(action)
            for k, v in obs.items():
                rows[k].append(v)
            actions.append(action)
            success.append(bool(info["success"]))
        episodes.append(_episode(rows, actions, success, reached, seed))
        done += len(actions)
        pending += len(actions)
        if pending >= _PROGRESS_EVERY:
            report(pending)
            pending = 0
        seed = None
        if done < job.steps:
            here = np.asarray(obs["achieved_goal"])
            others = cells[(cells != here).any(axis=1)]
            goal = others[goal_rng.integers(len(others))]
            obs, _ = env.reset(options={"reset_cell": here.astype(np.int64), "goal_cell": goal})
    report(pending)
    env.close()
    return episodes


def _episode(rows: dict[str, list[np.ndarray]], actions: list[int], success: list[bool],
             reached: bool, seed: int | None) -> EpisodeArrays:
    steps = len(actions)
    terminations = np.zeros(steps, dtype=bool)
    truncations = np.zeros(steps, dtype=bool)
    (terminations if reached else truncations)[-1] = True
    return EpisodeArrays(
        observations={k: np.stack(v).astype(np.float32) for k, v in rows.items()},
        actions=np.asarray(actions, dtype=np.int64),
        rewards=np.asarray(success[1:], dtype=np.float64),
        terminations=terminations,
        truncations=truncations,
        infos={"success": np.asarray(success, dtype=bool)},
        seed=seed,
    )


def description(recipe: Any) -> str:
    """The dataset description of a GridWorld recipe."""
    geometry = recipe.geometry
    name = geometry.name or "custom"
    return (
        f"Asymmetric GridWorld ({name} map, {geometry.rows}x{geometry.cols}, "
        f"{len(geometry.cells)} free cells, Discrete(4) actions) collected the D4RL way: a "
        "shortest-path (unit-cost, breadth-first) expert that takes a uniformly random action "
        f"with probability {recipe.controller.epsilon}, one episode per goal segment "
        "(terminated when the goal cell is reached, truncated after max_episode_steps), goals "
        "drawn uniformly from the free cells."
    )
