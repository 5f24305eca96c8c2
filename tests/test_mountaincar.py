"""The MountainCar family on gymnasium's own MountainCar-v0 (Discrete(3)) and
MountainCarContinuous-v0 (Box(1)): the goal wrapper, the hill-effort cost against hand-computed
transitions, the potential identity where it holds (and a self-loop where it cannot), the
noise-free expert on every task, and real Minari datasets built and relabelled by the CLI."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import minari
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from qprl_offline.cli import main
from qprl_offline.data.collect import build_dataset
from qprl_offline.data.recipes import REPO_ROOT, load_recipe, parse_recipe
from qprl_offline.data.storage import read_qprl_metadata
from qprl_offline.errors import QPRLError
from qprl_offline.families.envs import make_env
from qprl_offline.families.mountaincar import FAMILY
from qprl_offline.families.mountaincar.costs import HillEffortConfig, HillEffortCostModel
from qprl_offline.families.mountaincar.expert import MountainCarExpert, MountainCarExpertConfig
from qprl_offline.families.mountaincar.goals import GoalMountainCar
from qprl_offline.families.mountaincar.recipe import MountainCarRecipe
from qprl_offline.families.mountaincar.track import runs_over_the_crest
from qprl_offline.families.protocols import load_protocol, protocol_from_dict
from qprl_offline.families.registry import build_cost_model, family_for_env, load_cost_model

V0, CONTINUOUS = "MountainCar-v0", "MountainCarContinuous-v0"
ENV_IDS = (V0, CONTINUOUS)
COSTS = REPO_ROOT / "datasets" / "costs"
ASYM = load_cost_model(COSTS / "mountaincar-asym.yaml")
SYM = load_cost_model(COSTS / "mountaincar-sym.yaml")
PROTOCOLS = {V0: load_protocol("mountaincar"), CONTINUOUS: load_protocol("mountaincar-continuous")}
LEFT_HILL, RIGHT_SLOPE = -0.8, -0.2
"""Positions where the track rises to the left (slope 3 cos(-2.4) = -2.21) and to the right
(slope 3 cos(-0.6) = 2.48)."""


def _obs(*xs: float) -> np.ndarray:
    return np.array([[x, 0.0] for x in xs])


# ---------------------------------------------------------------------- the cost, by hand


def test_discrete_actions_cost_one_uphill_a_tenth_downhill_and_time_coasting() -> None:
    obs = _obs(LEFT_HILL, LEFT_HILL, LEFT_HILL, RIGHT_SLOPE, RIGHT_SLOPE)
    actions = np.array([0, 2, 1, 2, 0])  # left (up the left hill), right (down), none, ...
    np.testing.assert_allclose(ASYM.cost(obs, actions, obs), [1.01, 0.11, 0.01, 1.01, 0.11])
    np.testing.assert_allclose(SYM.cost(obs, actions, obs), [0.56, 0.56, 0.01, 0.56, 0.56])
    # Indices with a trailing axis read the same; one step (as the env wrapper passes it) too.
    np.testing.assert_allclose(ASYM.cost(obs, actions[:, None], obs), ASYM.cost(obs, actions, obs))
    assert float(ASYM.cost(obs[0], np.int64(0), obs[0])) == pytest.approx(1.01)
    for bad, match in ((np.array([0, 1, 3, 1, 1]), "are 0 .push left."),
                       (actions.astype(np.float32), "integer indices"),
                       (None, "needs the actions")):
        with pytest.raises(QPRLError, match=match):
            ASYM.cost(obs, bad, obs)


def test_continuous_forces_are_charged_by_their_magnitude_and_clipped() -> None:
    obs = _obs(RIGHT_SLOPE, RIGHT_SLOPE, RIGHT_SLOPE, LEFT_HILL)
    forces = np.array([[0.5], [-0.3], [1.7], [-0.25]], dtype=np.float32)
    np.testing.assert_allclose(ASYM.cost(obs, forces, obs), [0.51, 0.04, 1.01, 0.26], rtol=1e-6)
    np.testing.assert_allclose(SYM.cost(obs, forces, obs),
                               [0.285, 0.175, 0.56, 0.1475], rtol=1e-6)
    # The climb term (off in the shipped configs): h = sin(3 x) from 0 to sin(pi / 6) = 0.5.
    climb = HillEffortCostModel(HillEffortConfig(w_climb=2.0))
    climb_sym = HillEffortCostModel(HillEffortConfig(w_climb=2.0, symmetric=True))
    up, down = np.array([[0.0, 0.0]]), np.array([[math.pi / 18, 0.0]])
    coast = np.zeros((1, 1))
    assert climb.cost(up, coast, down)[0] == pytest.approx(0.01 + 1.0)
    assert climb.cost(down, coast, up)[0] == pytest.approx(0.01)
    assert climb_sym.cost(up, coast, down)[0] == climb_sym.cost(down, coast, up)[0] == \
        pytest.approx(0.01 + 0.5)
    with pytest.raises(QPRLError, match="shape"):
        ASYM.cost(obs, forces[:, 0], obs)


def test_cost_configs_round_trip_and_refuse_bad_values() -> None:
    assert ASYM.describe()["type"] == "hill_effort" and not ASYM.config.symmetric
    assert SYM.config.symmetric and SYM.config.w_up == ASYM.config.w_up
    assert build_cost_model(ASYM.describe()) == ASYM
    assert ASYM.potential_at(np.array([[0.3]])) == 0.0  # the appendix's costs have no potential
    for key, value, match in (("time_cost", 0.0, "time_cost must be > 0"),
                              ("w_down", 2.0, "w_down <= w_up"),
                              ("w_climb", -1.0, "w_climb must be >= 0"),
                              ("grade", 1.0, "Unknown key 'grade'")):
        with pytest.raises(QPRLError, match=match):
            build_cost_model({**ASYM.describe(), key: value})


def test_the_potential_identity_holds_exactly_where_the_effort_is_symmetric() -> None:
    rng = np.random.default_rng(0)
    obs = np.stack([rng.uniform(-1.2, 0.6, 500), rng.uniform(-0.07, 0.07, 500)], axis=1)
    nxt = np.stack([rng.uniform(-1.2, 0.6, 500), rng.uniform(-0.07, 0.07, 500)], axis=1)
    forces = rng.uniform(-1, 1, (500, 1))
    flat = dict(w_up=0.55, w_down=0.55, w_climb=2.0)
    asym = HillEffortCostModel(HillEffortConfig(**flat))
    sym = HillEffortCostModel(HillEffortConfig(**flat, symmetric=True))
    gap = asym.cost(obs, forces, nxt) - sym.cost(obs, forces, nxt)
    u = asym.potential_at(nxt[:, :1]) - asym.potential_at(obs[:, :1])
    np.testing.assert_allclose(gap, u, atol=1e-12)  # U = (w_climb / 2) sin(3 x), no clip
    assert np.ptp(u) > 1.0
    # The appendix's effort asymmetry is k u sign(slope), k = 0.45: not a potential.
    gap = ASYM.cost(obs, forces, nxt) - SYM.cost(obs, forces, nxt)
    np.testing.assert_allclose(gap, 0.45 * forces[:, 0] * np.sign(np.cos(3 * obs[:, 0])))


@pytest.mark.integration
def test_a_self_loop_in_the_real_env_breaks_the_potential_identity() -> None:
    # At x = -pi/9, cos(3 x) = 1/2: the continuous engine holds the car still with
    # u = 0.0025 * 0.5 / 0.0015 pushing uphill; a potential difference is 0 on s -> s.
    env = make_env(CONTINUOUS)
    obs, _ = env.reset(seed=0, options={"start": [-math.pi / 9, 0.0]})
    hold = np.array([0.0025 * 0.5 / 0.0015], dtype=np.float32)
    after, *_ = env.step(hold)
    np.testing.assert_allclose(after["observation"], obs["observation"], atol=1e-7)
    s, s2 = obs["observation"][None], after["observation"][None]
    gap = ASYM.cost(s, hold[None], s2) - SYM.cost(s, hold[None], s2)
    assert gap[0] == pytest.approx(0.45 * hold[0], rel=1e-5) and gap[0] > 0.3


# ---------------------------------------------------------------------- the goal wrapper


@pytest.mark.integration
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_wrapped_envs_pass_gymnasium_check_env(env_id: str) -> None:
    env = make_env(env_id)
    assert isinstance(env, GoalMountainCar) and family_for_env(env_id) is FAMILY
    assert env.observation_space["observation"].shape == (2,)
    assert env.observation_space["desired_goal"].dtype == np.float32
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)
    assert all("different from the unwrapped" in str(w.message) for w in caught), caught


@pytest.mark.integration
def test_reset_places_the_car_and_a_target_and_success_terminates_anywhere() -> None:
    env = make_env(V0)
    obs, info = env.reset(seed=1, options={"start": [0.49, 0.02], "target": -1.0})
    assert obs["observation"].tolist() == pytest.approx([0.49, 0.02])
    assert obs["desired_goal"].tolist() == [np.float32(-1.0)] and not info["success"]
    # The inner env's own flag test fires (x' >= 0.5); the target is elsewhere: no ending.
    obs, reward, terminated, _, info = env.step(2)
    v = 0.02 + 0.001 - 0.0025 * math.cos(3 * 0.49)
    assert obs["observation"].tolist() == pytest.approx([0.49 + v, v], abs=1e-6)
    assert obs["observation"][0] >= 0.5 and not terminated and reward == 0.0
    # A target on the left hill ends the episode as the car passes within 0.05 of it.
    obs, _ = env.reset(seed=1, options={"start": [-0.93, -0.03], "target": -1.0})
    _, reward, terminated, _, info = env.step(1)
    assert terminated and info["success"] and reward == 1.0
    # Without options: the env's own start at rest and the flag, whose window is x >= 0.5.
    obs, _ = env.reset(seed=3)
    assert -0.6 <= obs["observation"][0] <= -0.4 and obs["observation"][1] == 0
    assert obs["desired_goal"][0] == np.float32(0.55) and env.goal_radius == 0.05
    cont = make_env(CONTINUOUS)
    assert cont.reset(seed=3)[0]["desired_goal"][0] == np.float32(0.5)
    # start_noise is drawn from the seeded generator: same seed, same start.
    noisy = {"start": [-0.5], "start_noise": 0.02}
    a, b, c = (env.reset(seed=s, options=noisy)[0]["observation"][0] for s in (7, 7, 8))
    assert a == b != c and abs(a + 0.5) <= 0.02
    for bad, match in (({"target": 0.7}, "in \\[-1.2, 0.6\\]"),
                       ({"start": [0.0, 0.1]}, "velocity must be"),
                       ({"goal_radius": 0}, "goal radius")):
        with pytest.raises(QPRLError, match=match):
            env.reset(options=bad)


# ---------------------------------------------------------------------- the expert


def test_expert_is_stateless_vectorised_and_noisy_only_when_asked() -> None:
    obs = _obs(-0.5, -0.9, 0.1, 0.4)
    goal = np.array([[0.55], [0.2], [-1.0], [-0.5]])
    for discrete in (True, False):
        noisy = MountainCarExpert(MountainCarExpertConfig(random_action_prob=0.5),
                                  discrete=discrete, rng=np.random.default_rng(0))
        clean = noisy.noise_free()
        a = clean.act(obs, goal)
        np.testing.assert_array_equal(a, clean.act(obs, goal))
        if discrete:
            assert a.dtype == np.int64 and a.shape == (4,) and set(a.tolist()) <= {0, 1, 2}
        else:
            assert a.shape == (4, 1) and np.all(np.abs(a) <= 1)
        draws = np.stack([noisy.act(obs, goal) for _ in range(20)])
        assert (draws != a).any()
    # At rest the car pumps the way gravity starts it: downhill, towards the valley.
    u = MountainCarExpert(discrete=True).push(_obs(-0.8, -0.2), np.array([[0.55], [0.55]]))
    assert u.tolist() == [1.0, -1.0]
    with pytest.raises(QPRLError, match="random_action_prob"):
        MountainCarExpertConfig(random_action_prob=1.5)


@pytest.mark.integration
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_noise_free_expert_reaches_every_task_both_ways_of_pumping(env_id: str) -> None:
    protocol = PROTOCOLS[env_id]
    asym = FAMILY.scenario(protocol, ASYM, env_id, {})
    sym = FAMILY.scenario(protocol, SYM, env_id, {})
    tasks = [*protocol.tasks, *FAMILY.random_tasks(protocol, protocol.random_goals)]
    try:
        for task in tasks:
            for scenario in (asym, sym):
                runs = scenario.rollouts(task.start[0], task.goal[0], 0.05)
                assert all(r.success for r in runs), (task, runs)
                assert scenario.optimal_cost(np.array(task.start), np.array(task.goal),
                                             radius=0.05) == min(r.cost for r in runs)
        # From the valley bottom to the flag: pumping on descents only is far cheaper under
        # the asymmetric cost, and about as dear under the symmetric one.
        flag = protocol.tasks[0]
        along, descents = asym.rollouts(flag.start[0], flag.goal[0], 0.05)
        assert descents.cost < along.cost / 3 and descents.steps > along.steps
        along, descents = sym.rollouts(flag.start[0], flag.goal[0], 0.05)
        assert descents.cost == pytest.approx(along.cost, rel=0.15)
        assert asym.expert().descent_only
    finally:
        asym.close()
        sym.close()


class _GroundTruth:
    """A goal policy whose d is the scenario's own C* and whose Phi is the track's height:
    the diagnostics must rank it perfectly."""

    def __init__(self, scenario: object) -> None:
        self.scenario = scenario

    def distance(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return np.array([self.scenario.optimal_cost(o, g, radius=0.05)
                         for o, g in zip(observation, desired_goal, strict=True)])

    def potential(self, observation: np.ndarray) -> np.ndarray:
        return np.sin(3 * observation[:, 0])


@pytest.mark.integration
def test_diagnostics_rank_d_against_c_star_and_phi_against_the_height() -> None:
    protocol = PROTOCOLS[V0].with_overrides(diagnostic_pairs=12)
    scenario = FAMILY.scenario(protocol, ASYM, V0, {})
    try:
        diag = scenario.diagnostics(_GroundTruth(scenario), obs_dim=2)
    finally:
        scenario.close()
    assert diag["distance_spearman"] == pytest.approx(1.0) and diag["distance_pairs"] == 12
    assert diag["elevation_spearman"] == pytest.approx(1.0)
    assert "potential_spearman" not in diag  # the appendix's costs have no potential


# ---------------------------------------------------------------------- recipes, protocols


def test_shipped_recipes_and_protocols_parse() -> None:
    for name, env_id in (("mountaincar", V0), ("mountaincar-continuous", CONTINUOUS)):
        recipe = load_recipe(REPO_ROOT / "datasets" / f"{name}.yaml")
        assert isinstance(recipe, MountainCarRecipe) and recipe.env_id == env_id
        assert recipe.controller == MountainCarExpertConfig(descent_only_fraction=0.5)
        assert [e.cost.name for e in recipe.relabel] == ["mountaincar-asym.yaml",
                                                         "mountaincar-sym.yaml"]
        protocol = PROTOCOLS[env_id]
        assert protocol.env_id == env_id and protocol.family == "mountaincar"
        assert [t.name for t in protocol.tasks] == ["flag", "left-hill", "mid-right", "reverse",
                                                    "left-to-flag"]
        assert FAMILY.default_protocol(env_id, {}) == protocol
    doc = {"name": "x", "family": "mountaincar", "env_id": V0}
    for task, match in (({"start": 0.55, "goal": -0.5}, "past 0.5"),
                        ({"start": -0.5, "goal": -0.47}, "within the success threshold"),
                        ({"start": -0.5, "goal": 0.9}, "MountainCar position")):
        with pytest.raises(QPRLError, match=match):
            protocol_from_dict({**doc, "tasks": [{"name": "t", **task}]})
    with pytest.raises(QPRLError, match="unknown key 'gain'"):
        parse_recipe({"family": "mountaincar", "dataset_id": "qprl/x-v0",
                      "controller": {"gain": 1.0}})


def test_a_car_bound_over_the_right_crest_is_recognised() -> None:
    x = np.array([0.55, 0.5, 0.5, 0.0, 0.2, -0.5])
    v = np.array([-0.01, 0.01, -0.01, 0.01, 0.07, 0.06])
    assert runs_over_the_crest(x, v).tolist() == [True, True, False, False, True, False]


# ---------------------------------------------------------------------- datasets by the CLI


def _cli(capsys: pytest.CaptureFixture[str], *argv: str) -> str:
    code = main(list(argv))
    out, err = capsys.readouterr()
    assert code == 0, err
    return out


def _check_dataset(dataset_id: str, discrete: bool) -> list[minari.EpisodeData]:
    ds = minari.load_dataset(dataset_id)
    assert ds.total_steps == 2000
    episodes = list(ds.iterate_episodes())
    for ep in episodes:
        obs, steps = ep.observations, len(ep)
        assert obs["observation"].dtype == np.float32 and obs["observation"].shape == (steps + 1, 2)
        np.testing.assert_array_equal(obs["achieved_goal"], obs["observation"][:, :1])
        assert np.all(obs["desired_goal"] == obs["desired_goal"][0])  # one target a segment
        gap = np.abs(obs["achieved_goal"] - obs["desired_goal"])[:, 0]
        np.testing.assert_array_equal(ep.infos["success"], gap <= 0.05)
        assert ep.terminations[-1] == ep.infos["success"][-1] and not ep.infos["success"][:-1].any()
        if discrete:
            assert ep.actions.dtype == np.int64 and ep.actions.shape == (steps,)
        else:
            assert ep.actions.shape == (steps, 1) and np.all(np.abs(ep.actions) <= 1)
    assert np.mean([ep.terminations[-1] for ep in episodes[:-1]]) >= 0.9
    return episodes


@pytest.mark.integration
def test_datasets_build_and_relabel_through_the_cli(capsys: pytest.CaptureFixture[str],
                                                     tmp_path: Path) -> None:
    out = _cli(capsys, "dataset", "build", str(REPO_ROOT / "datasets" / "mountaincar.yaml"),
               "--steps", "2000", "--workers", "1", "--no-progress")
    assert "built qprl/mountaincar-v0" in out and "relabelled -> qprl/mountaincar-sym-v0" in out
    raw = _check_dataset("qprl/mountaincar-v0", discrete=True)
    meta = read_qprl_metadata("qprl/mountaincar-v0")
    assert meta["collection"]["descent_only_segments"] > 0 and meta["env_id"] == V0
    # Segments that pump on descents only push up the valley's climbs only by noise: per
    # step, much less uphill force than the others (measured 0.07 against 0.18).
    uphill = {True: [], False: []}
    for ep in raw:
        x, u = ep.observations["observation"][:-1, 0], ep.actions - 1.0
        push = np.abs(u) * (u * np.cos(3 * x) > 0) * (x < math.pi / 6)
        uphill[bool(ep.infos["descent_only"][0])].extend(push.tolist())
    assert np.mean(uphill[True]) < 0.6 * np.mean(uphill[False])
    # The first segment's seed replays it: the env's own start, the flag.
    ds = minari.load_dataset("qprl/mountaincar-v0")
    (first,) = ds.storage.get_episode_metadata([0])
    obs, _ = make_env(V0).reset(seed=int(first["seed"]))
    np.testing.assert_array_equal(obs["observation"], raw[0].observations["observation"][0])
    # Relabelled rewards are -cost, recomputed here by the appendix's rule.
    for dataset_id, up, down in (("qprl/mountaincar-asym-v0", 1.0, 0.1),
                                 ("qprl/mountaincar-sym-v0", 0.55, 0.55)):
        for ep, src in zip(minari.load_dataset(dataset_id).iterate_episodes(), raw[:5],
                           strict=False):
            x, u = src.observations["observation"][:-1, 0], src.actions - 1.0
            rate = np.where(u * np.cos(3 * x) > 0, up, down)
            np.testing.assert_allclose(-ep.rewards, 0.01 + np.abs(u) * rate, rtol=1e-6)
    out = _cli(capsys, "dataset", "relabel", "qprl/mountaincar-v0", "--cost",
               str(COSTS / "mountaincar-sym.yaml"), "--out", "qprl/mountaincar-sym2-v0")
    assert "qprl/mountaincar-sym2-v0" in out
    again = minari.load_dataset("qprl/mountaincar-sym2-v0")
    assert read_qprl_metadata(again)["cost_model"]["symmetric"] is True

    out = _cli(capsys, "dataset", "build",
               str(REPO_ROOT / "datasets" / "mountaincar-continuous.yaml"),
               "--steps", "2000", "--workers", "1", "--no-progress")
    assert "relabelled -> qprl/mountaincar-continuous-asym-v0" in out
    raw = _check_dataset("qprl/mountaincar-continuous-v0", discrete=False)
    ep = next(minari.load_dataset("qprl/mountaincar-continuous-asym-v0").iterate_episodes())
    np.testing.assert_allclose(-ep.rewards, ASYM.cost(raw[0].observations["observation"][:-1],
                                                      raw[0].actions,
                                                      raw[0].observations["observation"][1:]),
                               rtol=1e-6)


@pytest.mark.integration
def test_the_expert_through_qprl_eval_reports_cost_c_star_and_normalised_return(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    out = _cli(capsys, "eval", "expert", "--cost", str(COSTS / "mountaincar-asym.yaml"),
               "--protocol", "mountaincar", "--episodes", "2", "--random-goals", "4",
               "--out", str(tmp_path / "eval"), "--quiet")
    assert "C* the noise-free energy-pumping expert" in out
    data = json.loads((tmp_path / "eval" / "results.json").read_text())
    overall = data["overall"]
    assert overall["success_rate"] == 1.0 and overall["cost_efficiency"] == pytest.approx(1.0)
    assert overall["normalized_return"] == pytest.approx(100.0)
    assert data["reference"]["random_success"]["flag"] == 0.0
    flag = data["tasks"]["flag"]
    assert flag["return"] == pytest.approx(120.0 - flag["cost"])  # the protocol's bonus


@pytest.mark.integration
def test_same_seed_same_data_other_seed_other_data() -> None:
    base = {"family": "mountaincar", "env_id": CONTINUOUS, "total_steps": 600, "num_workers": 1,
            "controller": {"descent_only_fraction": 0.5}}
    for name, seed in (("a", 0), ("b", 0), ("c", 1)):
        build_dataset(parse_recipe({**base, "dataset_id": f"qprl/mc{name}-v0", "seed": seed}),
                      progress=False)
    a, b, c = (list(minari.load_dataset(f"qprl/mc{x}-v0").iterate_episodes()) for x in "abc")
    assert len(a) == len(b) > 3
    for x, y in zip(a, b, strict=True):
        np.testing.assert_array_equal(x.observations["observation"], y.observations["observation"])
        np.testing.assert_array_equal(x.actions, y.actions)
    assert not np.array_equal(a[0].observations["observation"], c[0].observations["observation"])
    kinds = {bool(ep.infos["descent_only"][0]) for ep in a + c}
    assert kinds == {True, False}  # both ways of pumping occur
