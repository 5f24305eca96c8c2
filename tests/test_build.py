"""Building datasets with the scripted expert in real MuJoCo, read back with plain Minari."""

from __future__ import annotations

from pathlib import Path

import gymnasium as gym
import gymnasium_robotics
import minari
import numpy as np
import pytest
from helpers_data import build_tiny_pointmaze

from qprl_offline.data.collect import CollectionResult, build_dataset, make_jobs, run_jobs
from qprl_offline.data.recipes import REPO_ROOT, load_recipe, parse_recipe
from qprl_offline.data.storage import read_qprl_metadata
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import split_steps
from qprl_offline.families.pointmaze.collect import (
    SUCCESS_RADIUS,
    pointmaze_env_kwargs,
    run_job,
)
from qprl_offline.families.pointmaze.expert import REST_SPEED, ExpertConfig, PointMazeExpert
from qprl_offline.families.pointmaze.geometry import STANDARD_ENV_IDS, MazeGeometry

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs

gym.register_envs(gymnasium_robotics)


def _episodes(dataset_id: str) -> list:
    return list(minari.load_dataset(dataset_id).iterate_episodes())


def test_build_round_trip_with_plain_minari(minari_root: Path) -> None:
    (raw_id,) = build_tiny_pointmaze(steps=3000, relabel_cost=None, num_workers=2)
    ds = minari.load_dataset(raw_id)
    assert ds.total_steps == 3000
    episodes = list(ds.iterate_episodes())
    assert len(episodes) == ds.total_episodes > 10
    chain_breaks = 0
    for i, ep in enumerate(episodes):
        obs = ep.observations
        assert set(obs) == {"observation", "achieved_goal", "desired_goal"}
        steps = len(ep)
        assert obs["observation"].shape == (steps + 1, 4)
        np.testing.assert_array_equal(obs["achieved_goal"], obs["observation"][:, :2])
        # One goal per episode.
        assert np.all(obs["desired_goal"] == obs["desired_goal"][0])
        assert ep.infos["success"].shape == (steps + 1,)
        # Split exactly where the goal is reached, or truncated (cap / end of a worker's share).
        dist = np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"], axis=1)
        assert not ep.terminations[:-1].any() and not ep.truncations[:-1].any()
        assert ep.terminations[-1] != ep.truncations[-1]
        if ep.terminations[-1]:
            assert dist[-1] <= SUCCESS_RADIUS and ep.infos["success"][-1]
        assert not ep.infos["success"][1:-1].any()
        assert np.all(dist[1:-1] > SUCCESS_RADIUS)
        # Sparse env reward: 1 on the success step only.
        np.testing.assert_array_equal(ep.rewards, ep.infos["success"][1:].astype(float))
        # The next episode continues from this one's last state.
        if i + 1 < len(episodes):
            nxt = episodes[i + 1].observations["observation"][0]
            if not np.array_equal(nxt, obs["observation"][-1]):
                chain_breaks += 1
                assert ep.truncations[-1]  # only where one worker's share ends
    assert chain_breaks == 1  # two workers: one seam
    assert sum(bool(ep.terminations[-1]) for ep in episodes) >= len(episodes) - 2

    meta = ds.storage.metadata
    assert {r.split("==")[0] for r in meta["requirements"]} >= {"minari", "mujoco", "numpy"}
    assert meta["author"] == {"qprl-offline"}
    qprl = read_qprl_metadata(ds)
    assert qprl["kind"] == "raw" and qprl["seed"] == 0 and qprl["env_id"] == "PointMaze_UMaze-v3"
    assert qprl["recipe"]["total_steps"] == 3000 and qprl["recipe"]["num_workers"] == 2
    assert qprl["env_kwargs"]["maze_map"] == MazeGeometry.from_map("umaze").to_list()

    env = ds.recover_environment(eval_env=True)
    assert env.spec.max_episode_steps == 300
    obs, _ = env.reset(seed=1)
    obs, *_ = env.step(env.action_space.sample())
    assert obs["observation"].shape == (4,)
    env.close()
    assert ds.recover_environment().spec.kwargs["continuing_task"] is True


def test_same_seed_same_data_other_seed_other_data(minari_root: Path) -> None:
    build_tiny_pointmaze("qprl/a-v0", steps=1500, seed=7, relabel_cost=None)
    build_tiny_pointmaze("qprl/b-v0", steps=1500, seed=7, relabel_cost=None)
    build_tiny_pointmaze("qprl/c-v0", steps=1500, seed=8, relabel_cost=None)
    a, b, c = _episodes("qprl/a-v0"), _episodes("qprl/b-v0"), _episodes("qprl/c-v0")
    assert len(a) == len(b)
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.observations["observation"], y.observations["observation"])
        np.testing.assert_array_equal(x.actions, y.actions)
        np.testing.assert_array_equal(x.observations["desired_goal"],
                                      y.observations["desired_goal"])
    assert not np.array_equal(a[0].actions[:10], c[0].actions[:10])


def collect(env_id: str, geometry: MazeGeometry, controller: ExpertConfig, total_steps: int,
            max_episode_steps: int, seed: int, num_workers: int, progress: bool
            ) -> CollectionResult:
    """PointMaze collection without writing a dataset (what build_dataset runs first)."""
    jobs = make_jobs(env_id, pointmaze_env_kwargs(geometry), controller,
                     split_steps(total_steps, num_workers), max_episode_steps, seed, num_workers)
    return run_jobs(run_job, jobs, progress)


def test_parallel_result_depends_only_on_seed_and_workers() -> None:
    geom = MazeGeometry.from_map("umaze")
    kwargs = dict(env_id="PointMaze_UMaze-v3", geometry=geom, controller=ExpertConfig(),
                  total_steps=800, max_episode_steps=1000, seed=3, progress=False)
    one = collect(num_workers=2, **kwargs)
    two = collect(num_workers=2, **kwargs)
    flat = [np.concatenate([e.actions for e in r.episodes]) for r in (one, two)]
    np.testing.assert_array_equal(*flat)
    assert one.steps == 800
    assert split_steps(10, 3) == [4, 3, 3] and split_steps(1, 2) == [1]


def test_settling_starts_every_segment_after_the_first_from_rest() -> None:
    geom = MazeGeometry.from_map("umaze")
    kwargs = dict(env_id="PointMaze_UMaze-v3", geometry=geom, total_steps=3000,
                  max_episode_steps=1000, seed=3, num_workers=1, progress=False)
    runs = {settle: collect(controller=ExpertConfig(settle_steps=settle), **kwargs).episodes
            for settle in (0, 200)}

    def start_speeds(episodes: list) -> np.ndarray:
        return np.array([np.linalg.norm(e.observations["observation"][0, 2:4])
                         for e in episodes[1:]])

    assert np.median(start_speeds(runs[0])) > 1.0  # D4RL: segments begin at speed
    assert (start_speeds(runs[200]) < REST_SPEED).all()
    for e in runs[200][:-1]:  # every finished segment reached its goal, then came to rest
        assert e.terminations[-1] and e.infos["success"].any()
    assert sum(len(e.actions) for e in runs[200]) == 3000
    with pytest.raises(QPRLError, match="settle_steps"):
        ExpertConfig(settle_steps=-1)


def _success_rate(maze: str, expert: PointMazeExpert, episodes: int, horizon: int) -> float:
    env = gym.make(STANDARD_ENV_IDS[maze], continuing_task=False, max_episode_steps=horizon,
                   disable_env_checker=True)
    reached = 0
    for ep in range(episodes):
        obs, _ = env.reset(seed=100 + ep)
        for _ in range(horizon):
            action = expert.act(obs["observation"][None], obs["desired_goal"][None])[0]
            obs, _, terminated, truncated, info = env.step(action)
            if info["success"] or terminated or truncated:
                break
        reached += bool(info["success"])
    env.close()
    return reached / episodes


@pytest.mark.parametrize("maze,horizon", [("umaze", 300), ("medium", 600)])
def test_expert_reaches_goals_in_the_real_env(maze: str, horizon: int) -> None:
    geom = MazeGeometry.from_map(maze)
    noisy = PointMazeExpert(geom, ExpertConfig(), rng=np.random.default_rng(0))
    assert _success_rate(maze, noisy.noise_free(), 12, horizon) == 1.0
    assert _success_rate(maze, noisy, 12, horizon) >= 0.9
    # The measurement can fail: a controller without gain goes nowhere.
    idle = PointMazeExpert(geom, ExpertConfig(kp=0.0, action_noise_std=0.0))
    assert _success_rate(maze, idle, 6, 100) <= 0.2


def test_expert_is_vectorised_and_in_bounds() -> None:
    geom = MazeGeometry.from_map("medium")
    expert = PointMazeExpert(geom, ExpertConfig(action_noise_std=0.0))
    rng = np.random.default_rng(0)
    cells = geom.free_cells()
    pos = geom.cell_to_xy(cells[rng.integers(len(cells), size=64)]) + rng.uniform(-.3, .3, (64, 2))
    goal = geom.cell_to_xy(cells[rng.integers(len(cells), size=64)])
    obs = np.concatenate([pos, rng.normal(size=(64, 2))], axis=1)
    batch = expert.act(obs, goal)
    rows = np.concatenate([expert.act(obs[i : i + 1], goal[i : i + 1]) for i in range(64)])
    np.testing.assert_array_equal(batch, rows)
    assert batch.shape == (64, 2) and np.all(np.abs(batch) <= 1.0)
    # The waypoint is the centre of the next cell on a BFS path (or the goal in its cell).
    wp = expert.waypoints(pos, goal)
    for p, g, w in zip(pos, goal, wp, strict=True):
        path = geom.shortest_cell_path(geom.xy_to_cell(p), geom.xy_to_cell(g))
        want = g if len(path) == 1 else geom.cell_to_xy(path[1])
        np.testing.assert_allclose(w, want)
    with pytest.raises(QPRLError, match="expects observation"):
        expert.act(obs[:, :2], goal)


def test_custom_maze_map_is_carried_into_the_env_spec(minari_root: Path) -> None:
    maze = [[1, 1, 1, 1, 1, 1], [1, 0, 0, 0, 0, 1], [1, 0, 1, 1, 0, 1], [1, 1, 1, 1, 1, 1]]
    (raw_id,) = build_tiny_pointmaze("qprl/ring-v0", steps=600, maze_map=maze, relabel_cost=None)
    ds = minari.load_dataset(raw_id)
    env = ds.recover_environment(eval_env=True)
    assert [list(map(int, r)) for r in env.unwrapped.maze.maze_map] == maze
    env.close()
    assert ds.spec.env_spec.kwargs["maze_map"] == maze
    geom = MazeGeometry.from_map(maze)
    for ep in ds.iterate_episodes():
        assert geom.is_free_xy(ep.observations["observation"][:, :2]).all()


def test_shipped_recipes_parse() -> None:
    for maze in ("umaze", "medium", "large", "giant"):
        recipe = load_recipe(REPO_ROOT / "datasets" / f"pointmaze-{maze}.yaml")
        assert recipe.dataset_id == f"qprl/pointmaze-{maze}-v0"
        assert recipe.total_steps == 1_000_000 and recipe.num_workers == 2
        assert recipe.resolved_env_id == STANDARD_ENV_IDS[maze]
        assert [e.dataset_id for e in recipe.relabel] == [
            f"qprl/pointmaze-{maze}-asym-v0", f"qprl/pointmaze-{maze}-sym-v0"]
        assert all(e.cost.is_file() for e in recipe.relabel)


def test_unknown_recipe_key_names_key_line_and_allowed(tmp_path: Path) -> None:
    file = tmp_path / "r.yaml"
    file.write_text("dataset_id: qprl/x-v0\nmaze_map: umaze\ntotal_stpes: 100\n")
    with pytest.raises(QPRLError) as err:
        load_recipe(file)
    msg = str(err.value)
    assert "'total_stpes'" in msg and "line 3" in msg and "total_steps" in msg and str(file) in msg
    file.write_text("dataset_id: qprl/x-v0\ncontroller:\n  kp: 1\n  gain: 2\n")
    with pytest.raises(QPRLError, match=r"unknown key 'gain' in the controller \(line 4\)"):
        load_recipe(file)
    file.write_text("dataset_id: qprl/x-v0\ncontroller:\n  settle_steps: 2.5\n")
    with pytest.raises(QPRLError, match="'settle_steps' counts steps"):
        load_recipe(file)
    file.write_text("dataset_id: qprl/x-v0\ncontroller:\n  settle_steps: 200\n")
    assert load_recipe(file).controller.settle_steps == 200
    file.write_text(
        "dataset_id: qprl/x-v0\nrelabel:\n  - cost: nowhere.yaml\n    dataset_id: q/y-v0\n"
    )
    with pytest.raises(QPRLError, match="nowhere.yaml' not found"):
        load_recipe(file)


@pytest.mark.parametrize(
    "maze_map,match",
    [
        ("mediumish", "Unknown maze map name"),
        ([[1, 1, 1], [1, 0, 1, 1], [1, 1, 1]], "not rectangular"),
        ([[1, 1, 1, 1], [1, 0, 0, 0], [1, 1, 1, 1]], "border must be all walls"),
        ([[1, 1, 1, 1], [1, 0, 2, 1], [1, 1, 1, 1]], "row 1, column 2"),
    ],
)
def test_malformed_maze_map_in_recipe(maze_map, match: str) -> None:
    with pytest.raises(QPRLError, match=match):
        parse_recipe({"dataset_id": "qprl/x-v0", "maze_map": maze_map})


def test_existing_output_fails_before_collecting(minari_root: Path) -> None:
    build_tiny_pointmaze("qprl/x-v0", steps=300, relabel_cost=None)
    recipe = parse_recipe({"dataset_id": "qprl/x-v0", "total_steps": 10**9})
    with pytest.raises(QPRLError, match="--force"):
        build_dataset(recipe, progress=False)  # would take hours if it collected first
    assert minari.load_dataset("qprl/x-v0").total_steps == 300


def test_env_id_must_be_an_installed_pointmaze(minari_root: Path) -> None:
    with pytest.raises(QPRLError, match="not a PointMaze env"):
        build_dataset(parse_recipe({"dataset_id": "qprl/x-v0", "env_id": "AntMaze_UMaze-v4",
                                    "total_steps": 10}), progress=False)
    with pytest.raises(QPRLError, match="Unknown gymnasium env id 'PointMaze_Huge-v3'"):
        build_dataset(parse_recipe({"dataset_id": "qprl/x-v0", "env_id": "PointMaze_Huge-v3",
                                    "total_steps": 10}), progress=False)
    assert list(minari_root.iterdir()) == []


def test_first_episode_seed_replays_its_start(minari_root: Path) -> None:
    (raw_id,) = build_tiny_pointmaze("qprl/seeded-v0", steps=300, relabel_cost=None)
    ds = minari.load_dataset(raw_id)
    (meta,) = ds.storage.get_episode_metadata([0])
    env = ds.recover_environment()
    obs, _ = env.reset(seed=meta["seed"])
    env.close()
    first = ds[0].observations
    np.testing.assert_array_equal(obs["observation"], first["observation"][0])
    np.testing.assert_array_equal(obs["desired_goal"], first["desired_goal"][0])
