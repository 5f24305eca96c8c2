"""LunarLander: the fuel cost model by hand, the goal env and its pushes in real Box2D, the
heuristic expert's landing rate, and `qprl dataset build` / `relabel` into real Minari
datasets whose costs match the live wrapper's step for step."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import gymnasium as gym
import h5py
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from qprl_offline.cli import main as qprl
from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.data.recipes import REPO_ROOT, load_recipe
from qprl_offline.data.storage import iter_episodes, load_dataset, read_qprl_metadata
from qprl_offline.errors import QPRLError
from qprl_offline.families.envs import make_env
from qprl_offline.families.lunarlander.costs import FuelCostModel, fuel_units
from qprl_offline.families.lunarlander.expert import LunarLanderExpert, landing_rate, rollout
from qprl_offline.families.lunarlander.goal_env import CRASHED, LANDED, OBS_DIM
from qprl_offline.families.protocols import load_protocol, protocol_from_dict
from qprl_offline.families.registry import (
    build_cost_model,
    family_for_cost_type,
    family_for_env,
    get_family,
    load_cost_model,
)

COSTS = REPO_ROOT / "datasets" / "costs"
ASYM, SYM = (load_cost_model(COSTS / f"lunarlander-{v}.yaml") for v in ("asym", "sym"))
T = 0.05
"""The shipped time cost per step."""


def _obs(n: int, crashed: tuple[float, ...] | None = None) -> np.ndarray:
    """n flat observations at altitude 0.5, not crashed unless ``crashed`` says so."""
    obs = np.zeros((n, OBS_DIM), dtype=np.float32)
    obs[:, 1] = 0.5
    if crashed is not None:
        obs[:, CRASHED] = crashed
    return obs


# ----- the cost model, by hand ----------------------------------------------------------------


def test_discrete_fuel_costs_by_hand_for_indices_floats_columns_and_one_hot() -> None:
    obs = _obs(4)
    # nothing, left engine, main engine, right engine: 3 per unit upwards, 1 sideways
    expected = np.array([T, T + 1.0, T + 3.0, T + 1.0])
    for action in (np.arange(4), np.arange(4.0), np.arange(4).reshape(4, 1), np.eye(4)):
        np.testing.assert_allclose(ASYM.cost(obs, action, obs), expected)
    np.testing.assert_allclose(SYM.cost(obs, np.arange(4), obs), [T, T + 2, T + 2, T + 2])
    assert float(ASYM.cost(obs[0], 2, obs[0])) == pytest.approx(T + 3.0)  # one step, a scalar
    assert float(ASYM.cost(obs[0], np.int64(1), obs[0])) == pytest.approx(T + 1.0)


def test_continuous_fuel_follows_the_env_throttle_law() -> None:
    # main fires only above 0, at (main + 1) / 2 in (0.5, 1]; the side engines only beyond
    # |lateral| 0.5, at |lateral|; both clipped to [-1, 1] first.
    cases = [
        ([0.0, 0.0], 0.0, 0.0),      # main at its threshold: off
        ([-1.0, 0.3], 0.0, 0.0),     # main off, lateral inside the dead band
        ([1e-6, 0.0], 0.5, 0.0),     # just above 0: already half power
        ([0.5, 0.0], 0.75, 0.0),
        ([1.0, 0.0], 1.0, 0.0),
        ([2.0, 0.0], 1.0, 0.0),      # clipped as the env clips it
        ([0.0, 0.5], 0.0, 0.0),      # lateral at its threshold: off
        ([0.0, 0.6], 0.0, 0.6),
        ([0.0, -0.8], 0.0, 0.8),     # the left engine
        ([0.2, -1.5], 0.6, 1.0),
    ]
    actions = np.array([a for a, _, _ in cases], dtype=np.float32)
    main, side = fuel_units(actions, (len(cases),))
    np.testing.assert_allclose(main, [m for _, m, _ in cases], atol=1e-6)
    np.testing.assert_allclose(side, [s for _, _, s in cases], atol=1e-6)
    obs = _obs(len(cases))
    np.testing.assert_allclose(ASYM.cost(obs, actions, obs), T + 3 * main + side)
    np.testing.assert_allclose(SYM.cost(obs, actions, obs), T + 2 * main + 2 * side)
    # Two steps of a batch: (2,) are two discrete actions, (2, 2) two continuous ones.
    np.testing.assert_allclose(ASYM.cost(obs[:2], np.array([2, 0]), obs[:2]), [T + 3, T])
    np.testing.assert_allclose(ASYM.cost(obs[:2], np.array([[1.0, 1.0], [0, 0]]), obs[:2]),
                               [T + 4, T])


def test_crash_penalty_on_entering_the_crash_only() -> None:
    before, after = _obs(3, crashed=(0, 0, 1)), _obs(3, crashed=(0, 1, 1))
    np.testing.assert_allclose(ASYM.cost(before, np.zeros(3, int), after), [T, T + 100, T])
    info = ASYM.step_info(before, np.zeros(3, int), after)
    assert info["hazard"].tolist() == [False, True, True]
    assert info["hazard_entry"].tolist() == [False, True, False]
    np.testing.assert_allclose(info["elevation"], 0.5)  # the altitude y
    assert (ASYM.potential_at(ASYM.positions(after)) == 0).all()


def test_asymmetric_is_symmetric_plus_main_minus_side_fuel() -> None:
    rng = np.random.default_rng(0)
    obs = _obs(256)
    for actions in (rng.integers(4, size=256), rng.uniform(-1.2, 1.2, (256, 2))):
        main, side = fuel_units(actions, (256,))
        gap = ASYM.cost(obs, actions, obs) - SYM.cost(obs, actions, obs)
        np.testing.assert_allclose(gap, main - side)
        assert ASYM.cost(obs, actions, obs).min() >= T  # strictly positive


def test_cost_config_round_trips_and_refuses_mistakes() -> None:
    assert build_cost_model(ASYM.describe()) == ASYM != SYM
    assert family_for_cost_type("fuel").name == "lunarlander"
    assert isinstance(ASYM, FuelCostModel) and "main 3 / side 1" in repr(ASYM)
    for bad, match in (({"w_up": 2}, "Unknown key 'w_up'"), ({"time_cost": 0}, "time_cost"),
                       ({"symmetric": "yes"}, "symmetric must be true or false"),
                       ({"crash_penalty": -1}, "crash_penalty")):
        with pytest.raises(QPRLError, match=match):
            build_cost_model({"type": "fuel", **bad})
    obs = _obs(2)
    for action, match in ((np.array([2.5, 0]), "whole numbers"), (np.array([4, 0]), "0..3"),
                          (np.zeros((2, 3)), "must have shape"), (None, "pass the step's")):
        with pytest.raises(QPRLError, match=match):
            ASYM.cost(obs, action, obs)
    with pytest.raises(QPRLError, match="dims \\[0, 1, 9\\]"):
        ASYM.cost(obs[:, :8], np.zeros(2, int), obs[:, :8])  # the env's bare state


# ----- protocols (files only) ---------------------------------------------------------------


def test_shipped_protocols_and_their_checks() -> None:
    family = get_family("lunarlander")
    assert family_for_env("LunarLander-v3") is family
    discrete, continuous = (load_protocol(REPO_ROOT / "eval" / f"{n}.yaml")
                            for n in ("lunarlander", "lunarlander-continuous"))
    assert discrete.option("continuous") is False and continuous.option("continuous") is True
    assert discrete.success_threshold == 0.2 and len(discrete.tasks) == 5
    assert family.default_protocol("LunarLander-v3", {"continuous": True}).name == (
        "lunarlander-continuous")
    assert family.eval_env_kwargs({}, continuous)["continuous"] is True
    with pytest.raises(QPRLError, match="collected with continuous=False"):
        family.eval_env_kwargs({"continuous": False}, continuous)
    base = {"name": "p", "family": "lunarlander", "env_id": "LunarLander-v3",
            "tasks": [{"name": "t", "start": [0.5, 0.0], "goal": [0.0, 0.0]}]}
    for change, match in (({"success_threshold": 0.3}, "wider than the pad"),
                          ({"tasks": [{"name": "t", "start": [0, 0], "goal": [0.5, 0]}]},
                           "one pad"),
                          ({"tasks": [{"name": "t", "start": [2, 0], "goal": [0, 0]}]},
                           "in \\[-1, 1\\]"),
                          ({"push_noise": -1}, "push_noise"), ({"continuous": 1}, "continuous")):
        with pytest.raises(QPRLError, match=match):
            protocol_from_dict({**base, **change})


# ----- the live env -------------------------------------------------------------------------


@pytest.mark.integration
@pytest.mark.parametrize("continuous", [False, True], ids=["discrete", "continuous"])
def test_wrapped_env_passes_gymnasiums_env_checker(continuous: bool) -> None:
    env = make_env("LunarLander-v3", {"continuous": continuous})
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    complaints = [str(w.message) for w in caught if "WARN" in str(w.message)
                  and "different from the unwrapped version" not in str(w.message)]
    assert complaints == []
    space = env.observation_space
    assert space["observation"].shape == (OBS_DIM,) and space["achieved_goal"].shape == (3,)
    assert env.action_space == (gym.spaces.Box(-1, 1, (2,), np.float32) if continuous
                                else gym.spaces.Discrete(4))
    env.close()


@pytest.mark.integration
def test_live_costs_for_main_side_none_and_a_crash() -> None:
    env = make_env("LunarLander-v3", {"continuous": False}, ASYM)
    obs, info = env.reset(seed=0)
    assert not info["hazard"] and (obs["desired_goal"] == [0, 0, 1]).all()
    costs = [env.step(a)[-1]["cost"] for a in (2, 1, 0, 3)]
    assert costs == [np.float32(T + 3), np.float32(T + 1), np.float32(T), np.float32(T + 1)]
    # With the engines off the lander falls onto its body: a crash, one hazard entry.
    for _ in range(500):
        obs, _, terminated, truncated, info = env.step(0)
        if terminated or truncated:
            break
    assert terminated and obs["observation"][CRASHED] == 1 and obs["observation"][LANDED] == 0
    assert info["hazard_entry"] and info["cost"] == np.float32(T + 100)
    assert info["is_success"] == 0.0 and info["env_reward"] == -100  # the env's own crash
    env.close()
    cont = make_env("LunarLander-v3", {"continuous": True}, ASYM)
    cont.reset(seed=0)
    below, above = ([cont.step(np.array(a, np.float32))[-1]["cost"] for a in pair]
                    for pair in (([0.0, 0.5], [-0.5, -0.4]), ([0.5, 0.0], [0.0, -0.7])))
    assert below == [np.float32(T), np.float32(T)]
    assert above == [np.float32(T + 3 * 0.75), np.float32(T + 0.7)]
    cont.close()


@pytest.mark.integration
def test_push_option_replaces_only_the_push() -> None:
    env = make_env("LunarLander-v3", {"continuous": False})
    own, _ = env.reset(seed=7)
    terrain = [list(map(tuple, p)) for p in env.unwrapped.sky_polys]
    own_steps = [env.step(2)[0]["observation"] for _ in range(5)]
    # push [0, 0] plus the whole of the env's own draw is the env's own episode
    same, _ = env.reset(seed=7, options={"push": [0.0, 0.0], "push_noise": 1.0})
    np.testing.assert_array_equal(same["observation"], own["observation"])
    np.testing.assert_array_equal([env.step(2)[0]["observation"] for _ in range(5)], own_steps)
    left, _ = env.reset(seed=7, options={"push": [-1.0, 0.0]})
    right, _ = env.reset(seed=7, options={"push": [1.0, 0.0]})
    assert [list(map(tuple, p)) for p in env.unwrapped.sky_polys] == terrain  # the seed's
    assert left["observation"][2] < 0 < right["observation"][2]  # vx follows the push
    assert left["observation"][2] == pytest.approx(-right["observation"][2], rel=1e-4)
    env.close()


@pytest.mark.integration
@pytest.mark.parametrize("continuous, landed", [(False, 18), (True, 20)],
                         ids=["discrete", "continuous"])
def test_noise_free_heuristic_lands_on_the_pad(continuous: bool, landed: int) -> None:
    # Measured on seeds 0..19: 18 discrete landings on the pad (two come to rest beside
    # it) and 20 continuous ones (86 and 99 of seeds 0..99).
    expert = LunarLanderExpert(continuous=continuous).noise_free()
    rate = landing_rate(expert, 20)
    assert round(rate["success"] * 20) == landed and rate["crashed"] == 0.0
    env = make_env("LunarLander-v3", {"continuous": continuous})
    out = rollout(env, expert, seed=0)
    assert out.success and out.landed and not out.crashed  # at rest, on both legs
    noisy = rollout(env, LunarLanderExpert(continuous=continuous,
                                           rng=np.random.default_rng(0)), seed=0)
    assert noisy.steps != out.steps  # the noise acts
    env.close()


# ----- datasets through the command line ----------------------------------------------------


def _episode_seeds(dataset_id: str) -> list[int]:
    """The reset seed Minari stored with each episode (hdf5 attributes, in episode order)."""
    data = Path(load_dataset(dataset_id).storage.data_path)
    with h5py.File(next(data.glob("*.hdf5"))) as f:
        return [int(f[f"episode_{k}"].attrs["seed"]) for k in range(len(f.keys()))]


def _replay_matches_relabel(raw_id: str, relabelled_id: str, model: FuelCostModel,
                            continuous: bool) -> int:
    """Replay every logged episode live (its seed, its actions) under ``model``'s
    CostWrapper; the replay must be the logged episode and its info costs and hazard entries
    the relabelled ones, exactly. Returns the number of hazard entries."""
    raw = list(iter_episodes(load_dataset(raw_id)))
    relabelled = list(iter_episodes(load_dataset(relabelled_id)))
    env = make_env("LunarLander-v3", {"continuous": continuous}, model)
    entries = 0
    for ep, seed, logged in zip(raw, _episode_seeds(raw_id), relabelled, strict=True):
        obs, _ = env.reset(seed=seed)
        live_cost, live_entry = [0.0], [False]
        for action in ep.actions:
            obs, _, _, _, info = env.step(action)
            live_cost.append(info["cost"])
            live_entry.append(info["hazard_entry"])
        np.testing.assert_array_equal(obs["observation"], ep.observations["observation"][-1])
        np.testing.assert_array_equal(np.float32(live_cost), logged.infos["cost"])
        np.testing.assert_array_equal(live_entry, logged.infos["hazard_entry"])
        np.testing.assert_array_equal(logged.rewards, -logged.infos["cost"][1:])
        entries += int(logged.infos["hazard_entry"].sum())
    env.close()
    return entries


@pytest.mark.integration
def test_continuous_recipe_builds_through_the_cli() -> None:
    recipe = REPO_ROOT / "datasets" / "lunarlander-continuous.yaml"
    assert qprl(["dataset", "build", str(recipe), "--steps", "2000", "--workers", "1"]) == 0
    meta = read_qprl_metadata("qprl/lunarlander-continuous-asym-v0")
    assert meta["env_kwargs"] == {"continuous": True} and meta["cost_model"]["type"] == "fuel"
    dataset = load_dataset("qprl/lunarlander-continuous-v0")
    assert dataset.total_steps == 2000 and dataset.action_space.shape == (2,)
    episodes = list(iter_episodes(dataset))
    for ep in episodes[:-1]:  # every episode but the budget's last ends on a landing or crash
        final = ep.observations["observation"][-1]
        assert ep.terminations[-1] and final[LANDED] + final[CRASHED] == 1
        assert ep.infos["is_success"][-1] == final[LANDED] * (abs(final[0]) <= 0.2)
    stats = read_qprl_metadata("qprl/lunarlander-continuous-v0")["collection"]
    assert stats["goals_reached"] >= len(episodes) - 2  # 98% land at the recipe's noise
    crashes = sum(int(e.observations["observation"][-1][CRASHED]) for e in episodes)
    assert _replay_matches_relabel("qprl/lunarlander-continuous-v0",
                                   "qprl/lunarlander-continuous-asym-v0", ASYM, True) == crashes


@pytest.mark.integration
def test_discrete_relabel_reproduces_the_live_wrapper_cost_exactly() -> None:
    recipe = REPO_ROOT / "datasets" / "lunarlander.yaml"
    assert load_recipe(recipe).continuous is False
    assert qprl(["dataset", "build", str(recipe), "--steps", "2000", "--workers", "1"]) == 0
    assert qprl(["dataset", "relabel", "qprl/lunarlander-v0", "--cost",
                 str(COSTS / "lunarlander-sym.yaml"), "--out", "qprl/lunarlander-mysym-v0"]) == 0
    raw = list(iter_episodes(load_dataset("qprl/lunarlander-v0")))
    assert raw[0].actions.dtype.kind == "i" and raw[0].actions.ndim == 1  # indices
    crashes = sum(int(e.observations["observation"][-1][CRASHED]) for e in raw)
    for dataset_id, model in (("qprl/lunarlander-asym-v0", ASYM),
                              ("qprl/lunarlander-mysym-v0", SYM)):
        assert _replay_matches_relabel("qprl/lunarlander-v0", dataset_id, model,
                                       False) == crashes
    # The data module finds the goal [x, y, landed] in the observation by itself.
    data = GoalDataModule("qprl/lunarlander-asym-v0", batch_size=8)
    data.setup()
    assert data.goal_dims.tolist() == [0, 1, LANDED] and data.obs_dim == OBS_DIM


@pytest.mark.integration
def test_expert_evaluation_finds_its_own_cost_as_c_star(tmp_path: Path) -> None:
    protocol = tmp_path / "p.yaml"
    protocol.write_text(
        "name: tiny\nfamily: lunarlander\nenv_id: LunarLander-v3\ncontinuous: true\n"
        "episodes_per_task: 2\nrandom_goals: 1\npush_noise: 0.1\n"
        "tasks:\n  - {name: left, start: [-1.0, 0.0], goal: [0.0, 0.0]}\n"
        "  - {name: drop, start: [0.0, 0.0], goal: [0.0, 0.0]}\n")
    assert qprl(["eval", "expert", "--cost", str(COSTS / "lunarlander-asym.yaml"),
                 "--protocol", str(protocol), "--out", str(tmp_path / "eval"), "--quiet",
                 "--no-reference", "--episodes", "3"]) == 0  # one more than the file says
    data = json.loads((tmp_path / "eval" / "results.json").read_text())
    assert data["overall"]["success_rate"] == 1.0
    for ep in data["episodes"]:  # C* is the heuristic's own cost on the same episode
        assert ep["optimal_cost"] == pytest.approx(ep["cost"], rel=1e-9)
    left = [ep["cost"] for ep in data["episodes"] if ep["task"] == "left"]
    drop = [ep["cost"] for ep in data["episodes"] if ep["task"] == "drop"]
    assert min(left) > max(drop)  # flying back from a push burns more fuel
