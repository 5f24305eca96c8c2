"""D4RL maze2d HDF5 files <-> Minari datasets with goal-dict observations.

The D4RL maze2d layout is one continuing trajectory of N rows: ``observations``
(N, 4), ``actions`` (N, 2), ``rewards``, ``terminals``, ``timeouts`` (N,),
``infos/goal`` (N, 2), ``infos/qpos`` and ``infos/qvel`` (N, 2). The point mass
is never reset, so ``observations[t + 1]`` follows ``actions[t]`` on every row.

Import (as the QRL authors read maze2d): trajectories are cut after row t
wherever the goal changes between t and t + 1, and wherever ``terminals[t]`` or
``timeouts[t]`` is set; the transition t -> t + 1 closes the trajectory, and the
next one starts at row t + 1. The last row has no successor and is dropped. A
cut marks ``terminated`` (the maze2d generator moved the goal because it was
reached, or ``terminals``) unless ``timeouts`` says truncated; the file's end is a
truncation. maze2d ``rewards[t]`` is the reward for moving *into* row t (an
off-by-one the QRL code documents), so step t gets ``rewards[t + 1]``.

Export writes the same layout back; import(export(d)) reproduces d's
observations, actions, rewards and flags.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import gymnasium as gym
import h5py
import numpy as np

from qprl_offline.data.storage import (
    ensure_writable,
    iter_episodes,
    load_dataset,
    read_qprl_metadata,
    write_dataset,
)
from qprl_offline.episodes import EpisodeArrays
from qprl_offline.errors import QPRLError
from qprl_offline.families.envs import make_env_spec
from qprl_offline.families.pointmaze.geometry import STANDARD_ENV_IDS, MazeGeometry

REQUIRED_KEYS = ("observations", "actions", "rewards", "terminals", "timeouts", "infos/goal")
"""Datasets a maze2d file must hold; ``infos/qpos`` and ``infos/qvel`` are optional."""
GOAL_CHANGE_TOL = 1e-5
"""Goal rows differing by more than this (L1) start a new trajectory (QRL's threshold)."""


def _read_d4rl(file: Path) -> dict[str, np.ndarray]:
    if not file.is_file():
        raise QPRLError(f"D4RL file {str(file)!r} does not exist.")
    try:
        with h5py.File(file, "r") as f:
            missing = [k for k in REQUIRED_KEYS if k not in f]
            if missing:
                raise QPRLError(
                    f"D4RL file {str(file)!r} lacks the key {missing[0]!r} (missing: "
                    f"{', '.join(missing)}). A maze2d file holds {', '.join(REQUIRED_KEYS)} "
                    "and optionally infos/qpos, infos/qvel."
                )
            keys = list(REQUIRED_KEYS) + [k for k in ("infos/qpos", "infos/qvel") if k in f]
            data = {}
            for k in keys:
                if not isinstance(f[k], h5py.Dataset):
                    raise QPRLError(f"D4RL file {str(file)!r}: {k!r} is a group, not an array.")
                data[k] = f[k][()]
    except OSError as err:
        raise QPRLError(
            f"D4RL file {str(file)!r} is not a readable HDF5 file ({err}); it may be "
            "truncated or corrupt. Download or export it again."
        ) from None
    _check_shapes(file, data)
    return data


def _check_shapes(file: Path, data: dict[str, np.ndarray]) -> None:
    obs = data["observations"]
    if obs.ndim != 2 or obs.shape[1] < 2:
        raise QPRLError(
            f"D4RL file {str(file)!r}: 'observations' has shape {obs.shape}; it must be (N, D) "
            "with D >= 2 (x, y first)."
        )
    n = obs.shape[0]
    if n < 2:
        raise QPRLError(f"D4RL file {str(file)!r}: 'observations' has {n} rows; need >= 2.")
    want = {
        "actions": 2,
        "rewards": 1,
        "terminals": 1,
        "timeouts": 1,
        "infos/goal": 2,
        "infos/qpos": 2,
        "infos/qvel": 2,
    }
    for key, ndim in want.items():
        if key not in data:
            continue
        arr = data[key]
        if arr.ndim != ndim or arr.shape[0] != n or (key == "infos/goal" and arr.shape[1] != 2):
            expected = "(N,)" if ndim == 1 else ("(N, 2)" if key == "infos/goal" else "(N, k)")
            raise QPRLError(
                f"D4RL file {str(file)!r}: {key!r} has shape {arr.shape}, expected {expected} "
                f"with N = {n} (the number of observation rows)."
            )
    for key, arr in data.items():
        if not (np.issubdtype(arr.dtype, np.number) or arr.dtype == np.bool_):
            raise QPRLError(
                f"D4RL file {str(file)!r}: {key!r} holds {arr.dtype} values, not numbers. A "
                "maze2d file stores float observations, actions, rewards and goals and bool "
                "terminals and timeouts."
            )
    for key in ("observations", "actions", "rewards", "infos/goal"):
        bad = ~np.isfinite(np.asarray(data[key], dtype=np.float64).reshape(n, -1)).all(axis=1)
        if bad.any():
            raise QPRLError(
                f"D4RL file {str(file)!r}: {key!r} holds NaN or inf at row {int(np.argmax(bad))}."
            )


def _check_maze(file: Path, positions: np.ndarray, geometry: MazeGeometry) -> None:
    """The positions must lie in the maze's free cells (a UMaze file under --maze-map large
    would otherwise import as nonsense). The ball's radius lets it graze a wall cell's edge,
    so one position in a thousand may fall outside."""
    outside = ~geometry.is_free_xy(np.asarray(positions, dtype=np.float64))
    if outside.mean() > 1e-3:
        raise QPRLError(
            f"D4RL file {str(file)!r} does not fit the maze {geometry.name or 'given'!r}: "
            f"{outside.mean():.1%} of its positions lie in walls or outside the map (first at "
            f"row {int(np.argmax(outside))}, x, y = {np.round(positions[np.argmax(outside)], 2)}"
            "). Positions are read in gymnasium-robotics' PointMaze frame (origin at the maze's "
            "centre). Pass the maze the file was recorded in (--maze-map umaze, medium or "
            "large)."
        )


def _check_actions(file: Path, actions: np.ndarray, space: gym.spaces.Space) -> None:
    if not isinstance(space, gym.spaces.Box):
        return
    acts = np.asarray(actions, dtype=np.float64)
    low, high = space.low.astype(np.float64), space.high.astype(np.float64)
    bad = ((acts < low - 1e-6) | (acts > high + 1e-6)).any(axis=1)
    if bad.any():
        row = int(np.argmax(bad))
        raise QPRLError(
            f"D4RL file {str(file)!r}: {int(bad.sum())} action rows lie outside the env's action "
            f"space [{low.min():g}, {high.max():g}] (first at row {row}: {acts[row]}). The "
            "file was not recorded in this env, or its actions are not normalised; fix the "
            "file (e.g. clip it to the space) before importing."
        )


def split_d4rl(data: dict[str, np.ndarray]) -> list[EpisodeArrays]:
    """Cut one continuing maze2d trajectory into goal-dict episodes (see the module doc)."""
    obs = np.asarray(data["observations"], dtype=np.float64)
    goal = np.asarray(data["infos/goal"], dtype=np.float64)
    n = len(obs)
    last = n - 2  # the last transition: row n-2 -> n-1
    goal_change = np.abs(goal[:-1] - goal[1:]).sum(-1) > GOAL_CHANGE_TOL
    terminals = np.asarray(data["terminals"], dtype=bool)[:-1]
    timeouts = np.asarray(data["timeouts"], dtype=bool)[:-1]
    ends = np.flatnonzero(goal_change | terminals | timeouts)
    if len(ends) == 0 or ends[-1] != last:
        ends = np.append(ends, last)
    rewards_next = np.asarray(data["rewards"], dtype=np.float64)[1:]
    actions = np.asarray(data["actions"])
    extra = {k.split("/", 1)[1]: np.asarray(data[k]) for k in ("infos/qpos", "infos/qvel")
             if k in data}
    episodes = []
    start = 0
    for end in ends:
        rows = slice(start, end + 2)  # observations start..end+1
        steps = end - start + 1
        terminated = bool(terminals[end]) or (bool(goal_change[end]) and not timeouts[end])
        term = np.zeros(steps, dtype=bool)
        trunc = np.zeros(steps, dtype=bool)
        (term if terminated else trunc)[-1] = True
        ep_obs = obs[rows]
        episodes.append(
            EpisodeArrays(
                observations={
                    "achieved_goal": ep_obs[:, :2].copy(),
                    "desired_goal": np.repeat(goal[start][None], steps + 1, axis=0),
                    "observation": ep_obs,
                },
                actions=actions[start : end + 1],
                rewards=rewards_next[start : end + 1],
                terminations=term,
                truncations=trunc,
                infos={k: v[rows] for k, v in extra.items()},
            )
        )
        start = end + 1
    return episodes


def _spaces(obs_dim: int, actions: np.ndarray) -> tuple[gym.spaces.Dict, gym.spaces.Box]:
    box2 = gym.spaces.Box(-np.inf, np.inf, (2,), np.float64)
    obs_space = gym.spaces.Dict(
        {
            "achieved_goal": box2,
            "desired_goal": box2,
            "observation": gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float64),
        }
    )
    low, high = float(np.min(actions)), float(np.max(actions))
    if low >= -1.0 and high <= 1.0:
        low, high = -1.0, 1.0
    act_space = gym.spaces.Box(low, high, (actions.shape[1],), np.float32)
    return obs_space, act_space


def import_d4rl(
    file: str | Path,
    out_id: str,
    env_id: str | None = None,
    maze_map: str | Sequence[Sequence[Any]] | None = None,
    force: bool = False,
) -> Path:
    """Import a D4RL maze2d HDF5 file as a Minari dataset; returns its folder.

    ``env_id`` / ``maze_map`` (a standard name or rows) give the dataset an env spec, so
    ``recover_environment`` works; with only ``maze_map`` the standard PointMaze id is used.
    """
    file = Path(file)
    ensure_writable(out_id, force)
    geometry = MazeGeometry.from_map(maze_map) if maze_map is not None else None
    if env_id is None and geometry is not None:
        env_id = STANDARD_ENV_IDS.get(geometry.name or "umaze")
    data = _read_d4rl(file)
    if geometry is not None:
        _check_maze(file, data["observations"][:, :2], geometry)
    episodes = split_d4rl(data)
    obs_space, act_space = _spaces(data["observations"].shape[1], data["actions"])
    env_spec = eval_spec = None
    env_kwargs: dict[str, Any] = {}
    if env_id is not None:
        env_kwargs = {"continuing_task": True, "reset_target": False}
        if geometry is not None:
            env_kwargs.update(geometry.env_kwargs())
        env_spec = make_env_spec(env_id, env_kwargs, 1_000_000)
        if "maze_map" in env_spec.kwargs:
            env_kwargs["maze_map"] = env_spec.kwargs["maze_map"]
        eval_spec = make_env_spec(env_id, env_kwargs, None)
        try:
            env = gym.make(env_spec)
        except (TypeError, ValueError, gym.error.Error) as err:
            raise QPRLError(
                f"Env {env_id!r} cannot be made as a maze2d env ({err}). import-d4rl reads "
                "PointMaze data: pass a PointMaze id (e.g. PointMaze_Medium-v3) or --maze-map."
            ) from None
        try:
            space = env.observation_space
            if not isinstance(space, gym.spaces.Dict) or space["observation"].shape != (
                obs_space["observation"].shape
            ):
                raise QPRLError(
                    f"Env {env_id!r} has observation space {space}, but {str(file)!r} holds "
                    f"observations of width {obs_space['observation'].shape[0]}. Pass the env "
                    "the file was recorded in."
                )
            obs_space, act_space = space, env.action_space
        finally:
            env.close()
        _check_actions(file, data["actions"], act_space)
    return write_dataset(
        out_id,
        episodes,
        observation_space=obs_space,
        action_space=act_space,
        env_spec=env_spec,
        eval_env_spec=eval_spec,
        description=(
            f"Imported from the D4RL maze2d file {file.name}: trajectories cut where the goal "
            "changes and at terminals/timeouts, observations as goal dicts."
        ),
        algorithm_name="D4RL maze2d (imported)",
        qprl_metadata={
            "kind": "raw",
            "origin": "d4rl-import",
            "source_file": str(file.resolve()),
            "env_id": env_id,
            "env_kwargs": env_kwargs,
        },
        force=force,
    )


def export_d4rl(dataset_id: str, file: str | Path) -> Path:
    """Write a goal-dict dataset in the D4RL maze2d layout (atomically); returns the file.

    Its episodes must chain (each starts where the previous ended), as datasets built or
    imported here do: the layout stores one continuing trajectory.
    """
    file = Path(file)
    dataset = load_dataset(dataset_id, require_goals=True)
    obs_rows, act_rows, goal_rows, rew_rows, term_rows, tout_rows = [], [], [], [], [], []
    prev_last: np.ndarray | None = None
    prev_reward = 0.0
    for ep in iter_episodes(dataset):
        obs = np.asarray(ep.observations["observation"])  # type: ignore[index]
        goal = np.asarray(ep.observations["desired_goal"])  # type: ignore[index]
        if prev_last is not None and not np.array_equal(prev_last, obs[0]):
            raise QPRLError(
                f"Dataset {dataset_id!r}: episode {ep.id} does not start where the previous "
                "episode ended, but the D4RL maze2d layout stores one continuing trajectory. "
                "Only chained datasets (built or imported by qprl) can be exported."
            )
        steps = len(ep)
        obs_rows.append(obs[:-1])
        act_rows.append(np.asarray(ep.actions, dtype=np.float32))
        goal_rows.append(goal[:-1])
        rew = np.empty(steps)
        rew[0] = prev_reward
        rew[1:] = ep.rewards[:-1]
        rew_rows.append(rew)
        term_rows.append(np.asarray(ep.terminations, dtype=bool))
        tout_rows.append(np.asarray(ep.truncations, dtype=bool) & ~np.asarray(ep.terminations))
        prev_last, prev_reward, last_goal = obs[-1], float(ep.rewards[-1]), goal[-1]
    if prev_last is None:
        raise QPRLError(f"Dataset {dataset_id!r} has no episodes to export.")
    # One more row carries the final observation (no action follows it).
    obs_all = np.concatenate([*obs_rows, prev_last[None]])
    arrays = {
        "observations": obs_all,
        "actions": np.concatenate([*act_rows, np.zeros((1, act_rows[0].shape[1]), np.float32)]),
        "rewards": np.concatenate([*rew_rows, [prev_reward]]),
        "terminals": np.concatenate([*term_rows, [False]]),
        "timeouts": np.concatenate([*tout_rows, [False]]),
        "infos/goal": np.concatenate([*goal_rows, last_goal[None]]),
        "infos/qpos": obs_all[:, :2],
        "infos/qvel": obs_all[:, 2:4] if obs_all.shape[1] >= 4 else np.zeros_like(obs_all[:, :2]),
    }
    # Like D4RL's own maze2d files, a reached goal shows as a goal change, not as terminals
    # (QRL's loader asserts terminals are all False); terminals stay only where the goal
    # does not change, so that import still reads the episode as terminated.
    goal = arrays["infos/goal"]
    changes = np.abs(goal[:-1] - goal[1:]).sum(-1) > GOAL_CHANGE_TOL
    arrays["terminals"][:-1] &= ~changes
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{file.name}.", suffix=".tmp", dir=file.parent)
    except OSError as err:
        raise QPRLError(f"Cannot write {str(file)!r}: {err}. Choose another --out.") from None
    os.close(fd)
    try:
        with h5py.File(tmp, "w") as f:
            for key, value in arrays.items():
                f.create_dataset(key, data=value)
            f.attrs["source_dataset"] = dataset_id
            f.attrs["qprl_metadata"] = json.dumps(read_qprl_metadata(dataset))
        try:  # export only what import accepts
            _read_d4rl(Path(tmp))
        except QPRLError as err:
            raise QPRLError(
                f"Dataset {dataset_id!r} cannot be exported as a D4RL file that import-d4rl "
                f"reads back: {str(err).replace(repr(tmp), 'the exported file')}"
            ) from None
        os.replace(tmp, file)  # atomic: a reader never sees a half-written file
    except OSError as err:
        raise QPRLError(f"Cannot write {str(file)!r}: {err}. Choose another --out.") from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return file
