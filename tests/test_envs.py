"""The cost wrapper online charges what the cost model charges offline, in real MuJoCo."""

from __future__ import annotations

import pickle
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

from qprl_offline.errors import QPRLError
from qprl_offline.families.envs import CostWrapper, env_factory, make_env
from qprl_offline.families.registry import load_cost_model

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs

COSTS_DIR = Path(__file__).resolve().parent.parent / "datasets" / "costs"


def flat(obs: dict | np.ndarray) -> np.ndarray:
    return obs["observation"] if isinstance(obs, dict) else obs


def rollout(env: gym.Env, steps: int, seed: int) -> dict[str, np.ndarray]:
    """Random actions; records flat obs before and after each step within episodes."""
    rng = np.random.default_rng(seed)
    env.action_space.seed(seed)
    obs, _ = env.reset(seed=seed)
    rec: dict[str, list] = {k: [] for k in ("obs", "act", "next", "reward", "cost", "hazard",
                                            "entry", "elev")}
    for _ in range(steps):
        action = rng.uniform(-1, 1, size=2)
        nxt, reward, terminated, truncated, info = env.step(action)
        rec["obs"].append(flat(obs))
        rec["act"].append(action)
        rec["next"].append(flat(nxt))
        rec["reward"].append(reward)
        rec["cost"].append(info["cost"])
        rec["hazard"].append(info["hazard"])
        rec["entry"].append(info["hazard_entry"])
        rec["elev"].append(info["elevation"])
        obs = nxt
        if terminated or truncated:
            obs, _ = env.reset()
    return {k: np.asarray(v) for k, v in rec.items()}


@pytest.mark.parametrize("name", ["umaze-asym", "medium-sym"])
def test_wrapper_online_matches_offline_costs(name: str) -> None:
    model = load_cost_model(COSTS_DIR / f"{name}.yaml")
    env = make_env(
        "PointMaze_UMaze-v3", model.geometry.env_kwargs(), model, continuing_task=True,
        max_episode_steps=150,
    )
    try:
        rec = rollout(env, 600, seed=0)
    finally:
        env.close()
    offline = model.step_info(rec["obs"], rec["act"], rec["next"])
    np.testing.assert_allclose(rec["cost"], offline["cost"], rtol=1e-6)
    np.testing.assert_allclose(rec["reward"], -rec["cost"])
    np.testing.assert_allclose(model.cost(rec["obs"], rec["act"], rec["next"]), rec["cost"],
                               rtol=1e-6)
    np.testing.assert_array_equal(rec["hazard"], offline["hazard"])
    np.testing.assert_array_equal(rec["entry"], offline["hazard_entry"])
    np.testing.assert_allclose(rec["elev"], offline["elevation"], rtol=1e-6)
    # The rollout really moved over the terrain (the comparison is not trivially of zeros).
    assert np.ptp(rec["elev"]) > 0.3 and np.all(rec["cost"] > 0)


def test_driving_into_a_hazard_cell_counts_one_entry() -> None:
    model = load_cost_model(COSTS_DIR / "medium-asym.yaml")  # hazard cell (1, 2)
    env = make_env("PointMaze_Medium-v3", cost_model=model, max_episode_steps=200)
    try:
        env.reset(seed=0, options={"reset_cell": np.array([2, 2]), "goal_cell": np.array([6, 6])})
        infos = [env.step(np.array([0.0, 1.0]))[4] for _ in range(60)]  # push up, into (1, 2)
    finally:
        env.close()
    entries = [i["hazard_entry"] for i in infos]
    assert sum(entries) == 1 and infos[-1]["hazard"]
    first = entries.index(True)
    assert infos[first]["cost"] > model.config.hazard_penalty
    assert all(i["cost"] < 1.0 for k, i in enumerate(infos) if k != first)


def test_flat_observations_are_supported() -> None:
    model = load_cost_model(COSTS_DIR / "umaze-asym.yaml")
    # FlattenObservation orders keys achieved_goal, desired_goal, observation: dims 0, 1 = xy.
    env = CostWrapper(gym.wrappers.FlattenObservation(gym.make("PointMaze_UMaze-v3")), model)
    try:
        rec = rollout(env, 100, seed=1)
    finally:
        env.close()
    assert rec["obs"].shape == (100, 8)
    np.testing.assert_allclose(rec["cost"], model.cost(rec["obs"], None, rec["next"]), rtol=1e-6)


def test_env_factory_is_picklable_and_runs_in_async_vector_env() -> None:
    model = load_cost_model(COSTS_DIR / "umaze-asym.yaml")
    thunk = env_factory("PointMaze_UMaze-v3", model.geometry.env_kwargs(), model,
                        max_episode_steps=50)
    assert isinstance(pickle.loads(pickle.dumps(thunk))(), CostWrapper)
    envs = gym.vector.AsyncVectorEnv([thunk, thunk])
    try:
        envs.reset(seed=0)
        _, reward, _, _, info = envs.step(np.zeros((2, 2), dtype=np.float32))
    finally:
        envs.close()
    assert reward.shape == (2,) and np.all(reward < 0)
    np.testing.assert_allclose(reward, -info["cost"])


def test_unknown_env_id_and_bad_kwargs_are_clear_errors() -> None:
    with pytest.raises(QPRLError, match=r"Unknown environment id 'PointMaze_Umaze-v3'\. Did you "
                       r"mean PointMaze_UMaze-v3"):
        make_env("PointMaze_Umaze-v3")
    with pytest.raises(QPRLError, match="rejected the keyword arguments"):
        make_env("PointMaze_UMaze-v3", {"maze_mapp": [[1]]})


def test_step_before_reset_is_refused() -> None:
    env = make_env("PointMaze_UMaze-v3", cost_model=load_cost_model(COSTS_DIR / "umaze-asym.yaml"))
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros(2))
    env.close()
