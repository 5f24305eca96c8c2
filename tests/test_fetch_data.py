"""FetchPush data: the scripted pushing expert in real MuJoCo, and `qprl dataset build` of the
fetchpush recipe into real Minari datasets (tiny sizes)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import gymnasium as gym
import gymnasium_robotics
import minari
import numpy as np
import pytest
import yaml

from qprl_offline.cli import main
from qprl_offline.data.collect import build_dataset
from qprl_offline.data.recipes import REPO_ROOT, load_recipe, parse_recipe
from qprl_offline.data.storage import read_qprl_metadata
from qprl_offline.errors import QPRLError
from qprl_offline.families.fetchpush.collect import split_episodes
from qprl_offline.families.fetchpush.expert import FetchPushExpert, FetchPushExpertConfig
from qprl_offline.families.fetchpush.recipe import FetchPushRecipe
from qprl_offline.families.pointmaze.recipe import PointMazeRecipe

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs

gym.register_envs(gymnasium_robotics)

RECIPE = REPO_ROOT / "datasets" / "fetchpush.yaml"
COSTS = [REPO_ROOT / "datasets" / "costs" / f"fetchpush-{v}.yaml" for v in ("asym", "sym")]
SUCCESS_THRESHOLD = 0.05
"""FetchPush's distance_threshold."""


def _final_success(expert: FetchPushExpert, episodes: int, seed: int = 1000) -> float:
    """Share of seeded 50-step episodes that end with info['is_success'] (a plain loop)."""
    env = gym.make("FetchPush-v4", disable_env_checker=True)
    reached = 0
    for ep in range(episodes):
        obs, _ = env.reset(seed=seed + ep)
        truncated = False
        while not truncated:
            action = expert.act(obs["observation"][None], obs["desired_goal"][None])[0]
            obs, _, terminated, truncated, info = env.step(action.astype(np.float32))
            assert not terminated
        reached += bool(info["is_success"])
    env.close()
    return reached / episodes


# ----- the expert ---------------------------------------------------------------------------


def test_noise_free_expert_pushes_to_the_goal_in_the_real_env() -> None:
    # Measured 100 of 100 (seeds 0..99); these seeds are other ones.
    expert = FetchPushExpert(FetchPushExpertConfig(action_noise_std=0.0))
    assert _final_success(expert, 20) >= 0.9
    # The measurement can fail: an expert without gain only "succeeds" where the goal
    # starts under the object.
    idle = FetchPushExpert(FetchPushExpertConfig(gain=1e-6, push_gain=1e-6,
                                                 action_noise_std=0.0))
    assert _final_success(idle, 10) <= 0.3


def test_noisy_expert_mostly_succeeds_and_differs_from_noise_free() -> None:
    noisy = FetchPushExpert(FetchPushExpertConfig(action_noise_std=0.2),
                            rng=np.random.default_rng(0))
    assert _final_success(noisy, 20) >= 0.8  # measured 99 of 100
    env = gym.make("FetchPush-v4", disable_env_checker=True)
    obs, _ = env.reset(seed=3)
    env.close()
    o, g = obs["observation"][None], obs["desired_goal"][None]
    clean = noisy.noise_free()
    assert clean.config.action_noise_std == 0.0 and clean.config.gain == noisy.config.gain
    np.testing.assert_array_equal(clean.act(o, g), clean.act(o, g))
    assert not np.array_equal(noisy.act(o, g), clean.act(o, g))


def _batch(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    obs = np.zeros((n, 25))
    centre = np.array([1.34, 0.75])
    obs[:, 0:2] = centre + rng.uniform(-0.2, 0.2, (n, 2))
    obs[:, 2] = rng.uniform(0.415, 0.55, n)
    obs[:, 3:5] = centre + rng.uniform(-0.15, 0.15, (n, 2))
    obs[:, 5] = 0.425
    obs[:, 6:9] = obs[:, 3:6] - obs[:, 0:3]
    goal = np.column_stack([centre + rng.uniform(-0.15, 0.15, (n, 2)), np.full(n, 0.425)])
    return obs, goal


def test_expert_is_vectorised_stateless_and_in_bounds() -> None:
    expert = FetchPushExpert(FetchPushExpertConfig(action_noise_std=0.0))
    obs, goal = _batch(256, np.random.default_rng(0))
    batch = expert.act(obs, goal)
    rows = np.concatenate([expert.act(obs[i : i + 1], goal[i : i + 1]) for i in range(256)])
    np.testing.assert_array_equal(batch, rows)
    np.testing.assert_array_equal(batch, expert.act(obs, goal))  # no hidden phase state
    assert batch.shape == (256, 4) and np.all(np.abs(batch) <= 1.0)
    assert np.all(batch[:, 3] == 0.0)
    noisy = FetchPushExpert(rng=np.random.default_rng(1)).act(obs, goal)
    assert np.all(np.abs(noisy) <= 1.0) and np.all(noisy[:, 3] == 0.0)
    with pytest.raises(QPRLError, match="expects observation"):
        expert.act(obs[:, :10], goal)
    with pytest.raises(QPRLError, match="desired_goal"):
        expert.act(obs, goal[:, :2])


def test_expert_phases_follow_the_geometry() -> None:
    cfg = FetchPushExpertConfig(action_noise_std=0.0)
    expert = FetchPushExpert(cfg)
    obj, goal = np.array([1.3, 0.7, 0.425]), np.array([1.5, 0.7, 0.425])  # push along +x

    def plan(grip: list[float], obj_pos: np.ndarray = obj) -> tuple[np.ndarray, bool]:
        o = np.zeros((1, 25))
        o[0, 0:3], o[0, 3:6] = grip, obj_pos
        target, pushing = expert.plan(o, goal[None])
        return target[0], bool(pushing[0])

    lineup = [obj[0] - cfg.approach_offset, obj[1]]
    # High and far: travel to the line-up point at approach height.
    target, pushing = plan([1.2, 0.9, 0.5])
    np.testing.assert_allclose(target, [*lineup, obj[2] + cfg.approach_height])
    assert not pushing
    # Low on the wrong side, the object in the way: rise in place first.
    target, pushing = plan([1.36, 0.7, 0.42])
    np.testing.assert_allclose(target, [1.36, 0.7, obj[2] + cfg.approach_height])
    # Above the line-up point: lower there.
    target, _ = plan([*lineup, 0.5])
    np.testing.assert_allclose(target, [*lineup, obj[2] + cfg.push_height])
    # Low behind the object on the line: push to just past the goal.
    target, pushing = plan([1.26, 0.705, 0.42])
    assert pushing
    np.testing.assert_allclose(target[:2], [goal[0] + cfg.push_overshoot - 0.04, 0.7])
    # Off the line: line up again instead of pushing the object sideways.
    _, pushing = plan([1.26, 0.7 + 2 * cfg.line_tolerance, 0.42])
    assert not pushing
    # Object on the goal: hold still.
    o = np.zeros((1, 25))
    o[0, 0:3], o[0, 3:6] = [1.44, 0.7, 0.42], goal + [0.01, 0, 0]
    np.testing.assert_array_equal(expert.act(o, goal[None]), np.zeros((1, 4)))


@pytest.mark.parametrize(
    "field,value,match",
    [
        ("gain", -1.0, "gain must be > 0"),
        ("push_speed", 0.0, "push_speed must be > 0"),
        ("action_noise_std", float("nan"), "action_noise_std must be a finite number"),
        ("random_episode_fraction", 1.5, r"random_episode_fraction must lie in \[0, 1\]"),
        ("push_height", 0.2, "push_height"),
    ],
)
def test_expert_config_names_the_bad_field(field: str, value: float, match: str) -> None:
    with pytest.raises(QPRLError, match=match):
        FetchPushExpertConfig(**{field: value})


# ----- recipes ------------------------------------------------------------------------------


def test_family_comes_from_the_family_key_or_the_env_id() -> None:
    assert isinstance(parse_recipe({"dataset_id": "qq/a-v0", "env_id": "FetchPush-v4"}),
                      FetchPushRecipe)
    recipe = parse_recipe({"dataset_id": "qq/a-v0", "family": "fetchpush"})
    assert isinstance(recipe, FetchPushRecipe)
    assert recipe.resolved_env_id == "FetchPush-v4" and recipe.max_episode_steps == 50
    assert recipe.eval_horizon == 50 and recipe.total_steps == 500_000
    assert parse_recipe({"dataset_id": "qq/a-v0", "family": "fetchpush",
                         "eval_max_episode_steps": 80}).eval_horizon == 80
    assert isinstance(parse_recipe({"dataset_id": "qq/a-v0"}), PointMazeRecipe)
    assert parse_recipe({"dataset_id": "qq/a-v0"}).to_dict()["family"] == "pointmaze"
    with pytest.raises(QPRLError, match="'family' must be one of pointmaze, fetchpush"):
        parse_recipe({"dataset_id": "qq/a-v0", "family": "antmaze"})


def test_bad_fetch_recipe_keys_name_key_line_and_family(tmp_path: Path) -> None:
    file = tmp_path / "r.yaml"
    file.write_text("dataset_id: qprl/x-v0\nenv_id: FetchPush-v4\nmaze_map: umaze\n")
    with pytest.raises(QPRLError) as err:
        load_recipe(file)
    msg = str(err.value)
    assert "unknown key 'maze_map' in the recipe (line 3)" in msg and str(file) in msg
    assert "max_episode_steps" in msg and "fetchpush recipe" in msg and "FetchPush-v4" in msg
    file.write_text("family: fetchpush\ndataset_id: qprl/x-v0\ncontroller:\n  gain: 5\n"
                    "  kp: 10\n")
    with pytest.raises(QPRLError, match=r"unknown key 'kp' in the controller \(line 5\)"):
        load_recipe(file)
    file.write_text("family: fetchpush\ndataset_id: qprl/x-v0\ncontroller:\n  gain: -5\n")
    with pytest.raises(QPRLError, match="gain must be > 0"):
        load_recipe(file)
    # And the other way round: Fetch settings are not maze settings.
    file.write_text("dataset_id: qprl/x-v0\nmaze_map: umaze\ncontroller:\n  push_gain: 5\n")
    with pytest.raises(QPRLError, match=r"unknown key 'push_gain' in the controller \(line 4\)"):
        load_recipe(file)


def test_split_episodes_keeps_episodes_whole() -> None:
    assert split_episodes(520, 2, 50) == [250, 270]
    assert split_episodes(500, 2, 50) == [250, 250]
    assert split_episodes(30, 2, 50) == [30]
    assert split_episodes(120, 3, 50) == [50, 70]


def test_not_a_fetchpush_env_fails_before_writing(minari_root: Path) -> None:
    recipe = parse_recipe({"dataset_id": "qprl/x-v0", "env_id": "FetchReach-v4",
                           "total_steps": 10})
    with pytest.raises(QPRLError, match="not a FetchPush env"):
        build_dataset(recipe, progress=False)
    assert list(minari_root.iterdir()) == []


# ----- building through the CLI -------------------------------------------------------------


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(["dataset", *argv])
    out, err = capsys.readouterr()
    return code, out, err


def _shipped_recipe(tmp_path: Path) -> tuple[Path, list[str]]:
    """The shipped recipe and the relabelled ids it makes."""
    data = yaml.safe_load(RECIPE.read_text())
    return RECIPE, [e["dataset_id"] for e in data["relabel"]]


def test_shipped_recipe_builds_through_the_cli(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, minari_root: Path
) -> None:
    recipe, relabelled = _shipped_recipe(tmp_path)
    code, out, err = _cli(capsys, "build", str(recipe), "--steps", "520", "--workers", "2",
                          "--no-progress")
    assert code == 0, err
    assert "built qprl/fetchpush-v0: 11 episodes, 520 steps" in out
    ds = minari.load_dataset("qprl/fetchpush-v0")
    assert ds.total_steps == 520 and ds.total_episodes == 11
    episodes = list(ds.iterate_episodes())
    # Two workers: 5 whole episodes each, the remainder a short last one.
    assert [len(ep) for ep in episodes] == [50] * 10 + [20]
    for ep in episodes:
        steps = len(ep)
        obs = ep.observations
        assert obs["observation"].shape == (steps + 1, 25) and ep.actions.shape == (steps, 4)
        np.testing.assert_array_equal(obs["achieved_goal"], obs["observation"][:, 3:6])
        assert np.all(obs["desired_goal"] == obs["desired_goal"][0])  # one goal per episode
        assert not ep.terminations.any()
        assert ep.truncations[-1] and not ep.truncations[:-1].any()
        success = ep.infos["is_success"]
        assert success.shape == (steps + 1,)
        dist = np.linalg.norm(obs["achieved_goal"] - obs["desired_goal"], axis=1)
        np.testing.assert_array_equal(success, (dist < SUCCESS_THRESHOLD).astype(np.float32))
        np.testing.assert_array_equal(ep.rewards, success[1:] - 1.0)  # sparse: -1 until there
        assert ep.infos["expert"].shape == (steps + 1,)
        assert np.all(ep.actions[:, 3] == 0.0)
    qprl = read_qprl_metadata(ds)
    assert qprl["kind"] == "raw" and qprl["seed"] == 0 and qprl["env_id"] == "FetchPush-v4"
    assert qprl["recipe"]["family"] == "fetchpush"
    assert qprl["recipe"]["total_steps"] == 520 and qprl["recipe"]["num_workers"] == 2
    assert qprl["recipe"]["controller"]["action_noise_std"] == 0.2
    stats = qprl["collection"]
    assert stats["episodes"] == 11 and stats["expert_episodes"] + stats["random_episodes"] == 11
    final = np.mean([ep.infos["is_success"][-1] for ep in episodes])
    assert stats["success_rate"] == pytest.approx(final) and final >= 0.5
    eval_env = ds.recover_environment(eval_env=True)
    assert eval_env.spec.id == "FetchPush-v4" and eval_env.spec.max_episode_steps == 50
    eval_env.close()
    # Every episode's seed replays its start.
    env = ds.recover_environment()
    for i in (0, 7):
        (meta,) = ds.storage.get_episode_metadata([i])
        obs, _ = env.reset(seed=int(meta["seed"]))
        for key in ("observation", "desired_goal"):
            np.testing.assert_array_equal(obs[key], episodes[i].observations[key][0])
    env.close()
    for dataset_id in relabelled:
        assert f"relabelled -> {dataset_id}" in out
        relabelled_ds = minari.load_dataset(dataset_id)
        assert relabelled_ds.total_steps == 520
        assert read_qprl_metadata(relabelled_ds)["source_dataset"] == "qprl/fetchpush-v0"
    code, out, _ = _cli(capsys, "info", "qprl/fetchpush-asym-v0")
    assert code == 0 and f"{round(final * 11)} of 11 end successful (info is_success)" in out
    assert "type incline, grade 0.25" in out

    # An existing dataset is not replaced without --force, and nothing is collected first.
    code, _, err = _cli(capsys, "build", str(recipe), "--steps", "100", "--no-progress")
    assert code == 2 and "already exists" in err and "--force" in err
    assert minari.load_dataset("qprl/fetchpush-v0").total_steps == 520
    code, _, err = _cli(capsys, "build", str(recipe), "--steps", "100", "--workers", "1",
                        "--force", "--no-progress")
    assert code == 0, err
    assert [len(ep) for ep in minari.load_dataset("qprl/fetchpush-v0").iterate_episodes()] == [
        50, 50]


def test_same_seed_same_data_other_seed_other_data(minari_root: Path) -> None:
    base = parse_recipe({"dataset_id": "qprl/fa-v0", "family": "fetchpush", "total_steps": 300,
                         "num_workers": 2, "controller": {"random_episode_fraction": 0.5}})
    build_dataset(base, progress=False)
    build_dataset(dataclasses.replace(base, dataset_id="qprl/fb-v0"), progress=False)
    build_dataset(dataclasses.replace(base, dataset_id="qprl/fc-v0", seed=1), progress=False)
    a, b, c = (list(minari.load_dataset(f"qprl/f{x}-v0").iterate_episodes()) for x in "abc")
    assert len(a) == len(b) == 6
    for x, y in zip(a, b, strict=True):
        for key in ("observation", "desired_goal"):
            np.testing.assert_array_equal(x.observations[key], y.observations[key])
        np.testing.assert_array_equal(x.actions, y.actions)
        np.testing.assert_array_equal(x.infos["expert"], y.infos["expert"])
    assert not np.array_equal(a[0].observations["desired_goal"], c[0].observations["desired_goal"])
    # Both kinds of episode occur: expert ones move towards the goal, random ones wander.
    kinds = {bool(ep.infos["expert"][0]) for ep in a + c}
    assert kinds == {True, False}


def test_shipped_recipe_parses() -> None:
    if not all(p.is_file() for p in COSTS):
        pytest.skip("the FetchPush cost configs are not written yet")
    recipe = load_recipe(RECIPE)
    assert isinstance(recipe, FetchPushRecipe)
    assert recipe.dataset_id == "qprl/fetchpush-v0" and recipe.resolved_env_id == "FetchPush-v4"
    assert recipe.total_steps == 500_000 and recipe.max_episode_steps == 50
    assert recipe.eval_horizon == 50 and recipe.num_workers == 2
    assert recipe.controller == FetchPushExpertConfig()  # the file spells out the defaults
    assert [e.dataset_id for e in recipe.relabel] == ["qprl/fetchpush-asym-v0",
                                                      "qprl/fetchpush-sym-v0"]
    assert [e.cost for e in recipe.relabel] == [p.resolve() for p in COSTS]
