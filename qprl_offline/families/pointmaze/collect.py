"""PointMaze collection, the D4RL Maze2D way.

The env runs as a continuing task (``continuing_task=True, reset_target=False``), and this
module picks goals itself: uniformly over the free cells other than the ball's own, with
the env's xy noise (``position_noise_range`` times the cell size). A Minari episode is one
goal segment, so ``desired_goal`` is constant in it. It ends with ``terminated=True`` on the
step the goal is reached, or with ``truncated=True`` after ``max_episode_steps``. Then a new
goal is drawn and the next episode starts from the current state: its first observation is
the previous episode's last one, with the new desired goal. With the controller's
``settle_steps``, a segment that reached its goal goes on, braking onto the goal, until the
ball is at rest (or for that many steps), and ends terminated then: the next one starts
from rest.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.episodes import EpisodeArrays
from qprl_offline.families.base import CollectionJob, Report
from qprl_offline.families.envs import make_expert_env
from qprl_offline.families.pointmaze.expert import REST_SPEED, PointMazeExpert
from qprl_offline.families.pointmaze.geometry import MazeGeometry

SUCCESS_RADIUS = 0.45
"""gymnasium-robotics PointMaze's goal radius (info['success'])."""
POINTMAZE_ENTRY = "gymnasium_robotics.envs.maze.point_maze:PointMazeEnv"
"""Entry point of the PointMaze envs the scripted expert drives."""
_PROGRESS_EVERY = 2000
"""Steps between progress-counter updates in a worker."""


def pointmaze_env_kwargs(geometry: MazeGeometry) -> dict[str, Any]:
    """Env kwargs of the collection env: this maze, continuing, goals set by the collector."""
    return {**geometry.env_kwargs(), "continuing_task": True, "reset_target": False}


def make_collection_env(env_id: str, env_kwargs: Mapping[str, Any], max_episode_steps: int
                        ) -> gym.Env:
    """The collection env; refuses ids that are not a PointMaze env."""
    return make_expert_env(
        env_id, env_kwargs, max_episode_steps, POINTMAZE_ENTRY,
        "a PointMaze env; the scripted expert drives gymnasium-robotics PointMaze only "
        "(e.g. PointMaze_UMaze-v3).",
    )


def run_job(job: CollectionJob, report: Report) -> list[EpisodeArrays]:
    """Collect ``job.steps`` PointMaze steps in one env; deterministic given ``job.seed``."""
    geometry = MazeGeometry.from_map(job.env_kwargs["maze_map"])
    reset_seq, noise_seq, goal_seq = job.seed.spawn(3)
    env = make_collection_env(job.env_id, job.env_kwargs, job.steps + 1)  # TimeLimit never fires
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
    settle = job.controller.settle_steps
    arrived, settled = False, 0  # this segment reached its goal; steps braking since
    for t in range(job.steps):
        steer = expert.settle if arrived else expert.act
        action = steer(obs["observation"][None], goal[None])[0].astype(np.float32)
        obs, reward, _, _, info = env.step(action)
        rows.append(obs["observation"].copy())
        actions.append(action)
        rewards.append(float(reward))
        success.append(bool(info["success"]))
        pending += 1
        if pending >= _PROGRESS_EVERY:
            report(pending)
            pending = 0
        settled += arrived
        arrived = arrived or bool(info["success"])
        at_rest = float(np.linalg.norm(obs["observation"][2:4])) < REST_SPEED
        reached = arrived and (not settle or at_rest or settled >= settle)
        last = t == job.steps - 1
        if reached or len(actions) >= job.max_episode_steps or last:
            episodes.append(_episode(rows, goal, actions, rewards, success, arrived,
                                     first_seed))
            first_seed = None
            arrived, settled = False, 0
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


def description(recipe: Any) -> str:
    """The dataset description of a PointMaze recipe."""
    geometry = recipe.geometry
    return (
        f"PointMaze ({geometry.describe_map() if geometry.name else 'custom map'}) collected "
        "the D4RL Maze2D way: a waypoint PD controller over a BFS cell planner with Gaussian "
        "action noise, a continuing task with goal resampling, one episode per goal segment "
        "(terminated when the goal is reached, truncated after max_episode_steps)."
        + (f" After each goal the expert brakes to rest on it (at most "
           f"{recipe.controller.settle_steps} steps), so every segment starts from rest."
           if recipe.controller.settle_steps else "")
    )
