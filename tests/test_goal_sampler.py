"""Goal sampler: structure of the flat arrays, goal mixture statistics, trajectory costs against a
plain-loop reference, seeding, and the GoalBatch shape checks. Synthetic data, numpy only."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from qprl_offline.data.batch import GOAL_BATCH_FIELDS, GoalBatch
from qprl_offline.data.goal_sampler import (
    CURRENT,
    FUTURE,
    RANDOM,
    FlatTransitions,
    GoalSampler,
    GoalSamplingConfig,
    lift_goals,
)
from qprl_offline.errors import QPRLError


def make_transitions(lengths: list[int], seed: int = 0, obs_dim: int = 4) -> FlatTransitions:
    """Episodes whose observation encodes (episode, time) so the tests can read indices back."""
    rng = np.random.default_rng(seed)
    obs, acts, costs, goals = [], [], [], []
    for e, t in enumerate(lengths):
        o = rng.normal(size=(t + 1, obs_dim)).astype(np.float32)
        o[:, 2] = e
        o[:, 3] = np.arange(t + 1)
        obs.append(o)
        acts.append(rng.uniform(-1, 1, size=(t, 2)))
        costs.append(rng.uniform(0.5, 2.0, size=t))
        goals.append(o[:, :2])
    return FlatTransitions.from_episodes(obs, acts, costs, achieved_goals=goals)


def reference_goal_costs(t: FlatTransitions, idx: np.ndarray, goal: np.ndarray):
    """Plain loop: walk the logged trajectory from s and add step costs until the goal."""
    costs = np.zeros(len(idx))
    mask = np.zeros(len(idx), dtype=bool)
    for b, (s, g) in enumerate(zip(idx, goal, strict=True)):
        if t.episode_index[s] == t.episode_index[g] and g >= s:
            mask[b] = True
            total = 0.0
            for k in range(s, g):
                total += float(t.costs[k])
            costs[b] = total
    return costs, mask


def test_flat_layout_matches_episodes() -> None:
    t = make_transitions([3, 0, 5])
    assert t.num_states == 4 + 1 + 6
    assert t.num_transitions == 8
    assert t.num_episodes == 3
    # final states (3, 4, 10) are states but not transitions; the empty episode is only a state
    assert set(t.valid_indices.tolist()) == set(range(11)) - {3, 4, 10}
    assert t.episode_start.tolist() == [0] * 4 + [4] + [5] * 6
    assert t.episode_end.tolist() == [3] * 4 + [4] + [10] * 6
    # successor of every transition is the next row of the same episode
    nxt = t.observations[t.valid_indices + 1]
    cur = t.observations[t.valid_indices]
    assert (nxt[:, 2] == cur[:, 2]).all() and (nxt[:, 3] == cur[:, 3] + 1).all()
    # padding rows carry no action and no cost
    assert (t.actions[[3, 4, 10]] == 0).all() and (t.costs[[3, 4, 10]] == 0).all()
    assert t.cum_costs[-1] == pytest.approx(float(t.costs.sum(dtype=np.float64)))


def test_from_episodes_rejects_misaligned_episode() -> None:
    with pytest.raises(ValueError, match="episode 0"):
        FlatTransitions.from_episodes([np.zeros((3, 2))], [np.zeros((3, 1))], [np.ones(3)])


@pytest.mark.parametrize(
    "probs", [(0.2, 0.5, 0.3), (0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.1, 0.0, 0.9)]
)
def test_goal_type_frequencies_match_probabilities(probs: tuple[float, float, float]) -> None:
    t = make_transitions([200] * 20)
    sampler = GoalSampler(t, GoalSamplingConfig(*probs, gamma=0.9))
    n = 100_000
    draw = sampler.sample_indices(n, np.random.default_rng(1))
    freq = np.bincount(draw.goal_types, minlength=3) / n
    for kind, p in zip((CURRENT, FUTURE, RANDOM), probs, strict=True):
        tol = 5 * np.sqrt(max(p * (1 - p), 1e-12) / n) + 1e-9  # five binomial std devs
        assert abs(freq[kind] - p) <= tol, (kind, freq, probs)
    # the types mean what they say
    cur = draw.goal_types == CURRENT
    assert (draw.goal_indices[cur] == draw.indices[cur]).all()


def test_future_goals_stay_in_episode_and_after_s() -> None:
    t = make_transitions([1, 2, 7, 30, 300])
    sampler = GoalSampler(t, GoalSamplingConfig(0.0, 1.0, 0.0, gamma=0.95))
    draw = sampler.sample_indices(50_000, np.random.default_rng(2))
    s, g = draw.indices, draw.goal_indices
    assert (g > s).all()
    assert (t.episode_index[g] == t.episode_index[s]).all()
    assert (g <= t.episode_end[s]).all()
    assert (g == t.episode_end[s]).any()  # short episodes clip to their final state


def test_geometric_offset_mean_and_clipping() -> None:
    # Long episodes: clipping is negligible, so offsets are Geometric(1 - gamma), mean 1/(1-gamma).
    gamma = 0.9
    t = make_transitions([5000] * 4)
    sampler = GoalSampler(t, GoalSamplingConfig(0.0, 1.0, 0.0, gamma=gamma))
    draw = sampler.sample_indices(100_000, np.random.default_rng(3))
    offsets = draw.goal_indices - draw.indices
    assert offsets.mean() == pytest.approx(1 / (1 - gamma), abs=0.2)
    assert (offsets == 1).mean() == pytest.approx(1 - gamma, abs=0.01)
    # One 3-step episode from s = 0: P(goal=1) = 1-g, P(2) = g(1-g), P(3) = g^2 (clipped tail).
    gamma = 0.5
    short = make_transitions([3])
    sampler = GoalSampler(short, GoalSamplingConfig(0.0, 1.0, 0.0, gamma=gamma))
    draw = sampler.sample_indices(60_000, np.random.default_rng(4))
    goals_from_0 = draw.goal_indices[draw.indices == 0]
    freq = np.bincount(goals_from_0, minlength=4)[1:] / goals_from_0.size
    np.testing.assert_allclose(freq, [0.5, 0.25, 0.25], atol=0.02)


def test_goal_costs_match_plain_loop_reference() -> None:
    t = make_transitions([4, 50, 1, 17, 120], seed=5)
    sampler = GoalSampler(t, GoalSamplingConfig(0.2, 0.5, 0.3, gamma=0.97))
    draw = sampler.sample_indices(4000, np.random.default_rng(6))
    batch = sampler.gather(draw)
    ref_costs, ref_mask = reference_goal_costs(t, draw.indices, draw.goal_indices)
    np.testing.assert_array_equal(batch["goal_in_trajectory"], ref_mask)
    np.testing.assert_allclose(batch["goal_costs"], ref_costs, rtol=1e-5, atol=1e-5)
    kinds = draw.goal_types
    assert (batch["goal_costs"][kinds == CURRENT] == 0).all()
    assert batch["goal_in_trajectory"][kinds != RANDOM].all()
    assert (batch["goal_costs"][kinds == FUTURE] > 0).all()


def test_batch_arrays_are_the_logged_transitions() -> None:
    t = make_transitions([10, 20, 30])
    sampler = GoalSampler(t)
    draw = sampler.sample_indices(512, np.random.default_rng(7))
    b = sampler.gather(draw)
    np.testing.assert_array_equal(b["observations"], t.observations[draw.indices])
    np.testing.assert_array_equal(b["next_observations"], t.observations[draw.indices + 1])
    np.testing.assert_array_equal(b["actions"], t.actions[draw.indices])
    np.testing.assert_array_equal(b["costs"], t.costs[draw.indices])
    # without goal_dims a goal is the full goal observation
    np.testing.assert_array_equal(b["goals"], t.observations[draw.goal_indices])
    np.testing.assert_array_equal(b["random_goals"], t.observations[draw.random_indices])
    assert set(b) == {*GOAL_BATCH_FIELDS, "hazard_entries"}
    assert not b["hazard_entries"].any()  # these episodes carry no hazard flags


def test_goals_are_lifted_with_template() -> None:
    t = make_transitions([10, 20])
    template = np.array([9.0, 9.0, -1.0, -2.0], dtype=np.float32)
    sampler = GoalSampler(t, goal_dims=[0, 1], goal_template=template)
    draw = sampler.sample_indices(256, np.random.default_rng(8))
    b = sampler.gather(draw)
    for key, which in (("goals", draw.goal_indices), ("random_goals", draw.random_indices)):
        np.testing.assert_array_equal(b[key][:, :2], t.achieved_goals[which])
        assert (b[key][:, 2:] == template[2:]).all()
    lifted = lift_goals(np.array([[1.0, 2.0], [3.0, 4.0]]), template, np.array([0, 1]))
    np.testing.assert_array_equal(lifted, [[1, 2, -1, -2], [3, 4, -1, -2]])
    with pytest.raises(ValueError, match="trailing dim"):
        lift_goals(np.zeros(3), template, np.array([0, 1]))


def test_random_goals_cover_all_states_uniformly() -> None:
    t = make_transitions([3, 4])  # 9 states, final ones included
    sampler = GoalSampler(t)
    rng = np.random.default_rng(9)
    picks = np.concatenate([sampler.sample_indices(1000, rng).random_indices for _ in range(90)])
    freq = np.bincount(picks, minlength=t.num_states) / picks.size
    np.testing.assert_allclose(freq, 1 / t.num_states, atol=0.01)
    assert sampler.random_goals(5, rng).shape == (5, t.obs_dim)
    # the mixture's random-type goals are uniform over all states too
    only_random = GoalSampler(t, GoalSamplingConfig(0.0, 0.0, 1.0))
    picks = only_random.sample_indices(90_000, rng).goal_indices
    freq = np.bincount(picks, minlength=t.num_states) / picks.size
    np.testing.assert_allclose(freq, 1 / t.num_states, atol=0.01)


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"p_current": 0.5, "p_future": 0.5, "p_random": 0.5}, "sum to 1"),
        ({"p_current": 0.0, "p_future": 0.5, "p_random": 0.3}, "sum to 1"),
        ({"p_current": -0.2, "p_future": 0.9, "p_random": 0.3}, "p_current"),
        ({"gamma": 1.0}, "gamma"),
    ],
)
def test_bad_sampling_config_is_an_error(kwargs: dict, match: str) -> None:
    with pytest.raises(QPRLError, match=match):
        GoalSamplingConfig(**kwargs)


def test_same_seed_same_batch_different_seed_different() -> None:
    t = make_transitions([40, 60, 80])
    sampler = GoalSampler(t, goal_dims=[0, 1])
    a = sampler.sample(128, np.random.default_rng(11))
    b = sampler.sample(128, np.random.default_rng(11))
    c = sampler.sample(128, np.random.default_rng(12))
    for key in GOAL_BATCH_FIELDS:
        np.testing.assert_array_equal(a[key], b[key])
    assert not np.array_equal(a["observations"], c["observations"])
    assert not np.array_equal(a["goals"], c["goals"])


def test_bad_goal_dims_is_an_error() -> None:
    with pytest.raises(ValueError, match="goal_dims"):
        GoalSampler(make_transitions([5]), goal_dims=[0, 7])


# ---------------------------------------------------------------------- GoalBatch


def numpy_batch(b: int = 6, obs_dim: int = 4, act_dim: int = 2) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(0)
    return {
        "observations": rng.normal(size=(b, obs_dim)),
        "actions": rng.normal(size=(b, act_dim)),
        "next_observations": rng.normal(size=(b, obs_dim)),
        "costs": rng.uniform(size=b),
        "goals": rng.normal(size=(b, obs_dim)),
        "goal_costs": rng.uniform(size=b),
        "goal_in_trajectory": rng.uniform(size=b) > 0.5,
        "random_goals": rng.normal(size=(b, obs_dim)),
    }


def test_goal_batch_from_numpy_and_to() -> None:
    batch = GoalBatch.from_numpy(numpy_batch())
    assert batch.observations.dtype == torch.float32
    assert batch.goal_in_trajectory.dtype == torch.bool
    assert (batch.batch_size, batch.obs_dim, batch.action_dim) == (6, 4, 2)
    moved = batch.to("cpu")
    assert isinstance(moved, GoalBatch) and torch.equal(moved.goals, batch.goals)
    text = repr(batch)
    assert "observations=(6, 4)" in text and "goal_in_trajectory=(6,):bool" in text
    with pytest.raises(ValueError, match="unknown fields"):
        GoalBatch.from_numpy({**numpy_batch(), "rewards": np.zeros(6)})


@pytest.mark.parametrize(
    "field, value, match",
    [
        ("goals", np.zeros((6, 5)), "goals has trailing dim 5"),
        ("next_observations", np.zeros((6, 3)), "next_observations has trailing dim 3"),
        ("costs", np.zeros((6, 1)), "costs must have 1 dims"),
        ("goal_costs", np.zeros(5), "goal_costs has batch size 5"),
        ("actions", np.zeros(6), "actions must have 2 dims"),
    ],
)
def test_goal_batch_rejects_wrong_shapes(field: str, value: np.ndarray, match: str) -> None:
    arrays = numpy_batch()
    arrays[field] = value
    with pytest.raises(ValueError, match=match):
        GoalBatch.from_numpy(arrays)


def test_goal_batch_rejects_wrong_dtype_and_non_tensors() -> None:
    tensors = {k: torch.as_tensor(v) for k, v in numpy_batch().items()}
    with pytest.raises(ValueError, match="observations must be torch.float32"):
        GoalBatch(**tensors)  # float64 from numpy
    good = GoalBatch.from_numpy(numpy_batch())
    fields = {k: getattr(good, k) for k in GOAL_BATCH_FIELDS}
    with pytest.raises(ValueError, match="goal_in_trajectory must be torch.bool"):
        GoalBatch(**{**fields, "goal_in_trajectory": fields["goal_in_trajectory"].float()})
    with pytest.raises(ValueError, match="costs must be a torch.Tensor"):
        GoalBatch(**{**fields, "costs": np.zeros(6, dtype=np.float32)})


# ---------------------------------------------------------------------- actor goals and chaining


def chained_transitions() -> FlatTransitions:
    """Episodes 0 -> 1 -> 2 continue one another (each starts at the previous one's last state);
    episode 3 starts elsewhere (another run), and episode 4 continues episode 3."""
    rng = np.random.default_rng(0)
    lengths = [4, 3, 5, 6, 2]
    joins = [False, True, True, False, True]
    obs, acts, costs = [], [], []
    for t, join in zip(lengths, joins, strict=True):
        o = rng.normal(size=(t + 1, 3)).astype(np.float32)
        if join:
            o[0] = obs[-1][-1]
        obs.append(o)
        acts.append(rng.uniform(-1, 1, size=(t, 2)))
        costs.append(rng.uniform(0.5, 2.0, size=t))
    return FlatTransitions.from_episodes(obs, acts, costs)


def test_chaining_joins_only_episodes_that_continue_one_another() -> None:
    t = chained_transitions()
    assert t.num_trajectories == 5 and (t.trajectory_end == t.episode_end).all()
    assert t.chain() == 3 and t.num_trajectories == 2
    first_run = t.episode_index <= 2
    assert (t.trajectory_index[first_run] == 0).all()
    assert (t.trajectory_index[~first_run] == 1).all()
    assert (t.trajectory_end[first_run] == t.episode_end[t.episode_index == 2][0]).all()
    assert (t.trajectory_end[~first_run] == t.num_states - 1).all()


def test_chained_future_goals_cross_segments_but_never_a_gap() -> None:
    t = chained_transitions()
    t.chain()
    sampler = GoalSampler(t, GoalSamplingConfig(0.0, 1.0, 0.0, gamma=0.8,
                                                actor_goals="future_uniform"))
    draw = sampler.sample_indices(20_000, np.random.default_rng(1))
    for goals in (draw.goal_indices, draw.actor_goal_indices):
        same_run = t.trajectory_index[goals] == t.trajectory_index[draw.indices]
        assert same_run.all() and (goals > draw.indices).all()
        crossed = t.episode_index[goals] != t.episode_index[draw.indices]
        assert crossed.any()  # goals reach into later segments of the same run
    # Trajectory costs across a boundary are the logged step costs, the boundary free.
    batch = sampler.gather(draw)
    expected = [t.costs[s:g].sum() for s, g in zip(draw.indices, draw.goal_indices, strict=True)]
    np.testing.assert_allclose(batch["goal_costs"], expected, rtol=1e-5)
    assert batch["goal_in_trajectory"].all()


def test_uniform_actor_goals_cover_the_rest_of_the_trajectory() -> None:
    t = make_transitions([50])
    sampler = GoalSampler(t, GoalSamplingConfig(actor_goals="future_uniform"))
    draw = sampler.sample_indices(40_000, np.random.default_rng(2))
    offsets = draw.actor_goal_indices - draw.indices
    remaining = t.episode_end[draw.indices] - draw.indices
    assert (offsets >= 1).all() and (offsets <= remaining).all()
    # Uniform over 1..remaining: the offset's mean is (remaining + 1) / 2.
    assert (offsets / (remaining + 1)).mean() == pytest.approx(0.5, abs=0.01)
    # The critic's goals are untouched by the actor's draw: same indices as without it.
    plain = GoalSampler(t, GoalSamplingConfig()).sample_indices(40_000, np.random.default_rng(2))
    np.testing.assert_array_equal(plain.goal_indices, draw.goal_indices)
    batch = GoalBatch.from_numpy(sampler.gather(draw))
    assert batch.actor_goals is not None and batch.policy_goals is batch.actor_goals
    assert GoalBatch.from_numpy(sampler.gather(plain)).actor_goals is None
    with pytest.raises(QPRLError, match="actor_goals='random'"):
        GoalSamplingConfig(actor_goals="random")


def hazard_transitions() -> FlatTransitions:
    """Two 100-step episodes with a hazard entry at steps 40 and 90 of the first."""
    rng = np.random.default_rng(0)
    obs = [rng.normal(size=(101, 3)).astype(np.float32) for _ in range(2)]
    entries = [np.isin(np.arange(100), [40, 90]), np.zeros(100, dtype=bool)]
    return FlatTransitions.from_episodes(obs, [np.zeros((100, 2))] * 2, [np.ones(100)] * 2,
                                         hazard_entries=entries)


def test_hazard_entries_reach_the_batches() -> None:
    t = hazard_transitions()
    assert np.flatnonzero(t.hazard_entries).tolist() == [40, 90]
    sampler = GoalSampler(t, GoalSamplingConfig())
    draw = sampler.sample_indices(5000, np.random.default_rng(0))
    batch = GoalBatch.from_numpy(sampler.gather(draw))
    assert batch.hazard_entries is not None
    np.testing.assert_array_equal(batch.hazard_entries.numpy(), np.isin(draw.indices, [40, 90]))


def test_oversampling_scales_the_share_near_entries_by_the_factor_and_nothing_else() -> None:
    t = hazard_transitions()
    plain = GoalSampler(t, GoalSamplingConfig(hazard_window=5))
    heavy = GoalSampler(t, GoalSamplingConfig(hazard_oversample=8.0, hazard_window=5))
    near = heavy.near_hazard
    assert np.flatnonzero(near).tolist() == [36, 37, 38, 39, 40, 86, 87, 88, 89, 90]
    n = 200_000
    share = {name: near[s.sample_indices(n, np.random.default_rng(1)).indices].mean()
             for name, s in (("plain", plain), ("heavy", heavy))}
    # 10 of 200 transitions: share 0.05 uniformly, 80 / 270 with weight 8.
    assert share["plain"] == pytest.approx(10 / 200, abs=0.003)
    assert share["heavy"] == pytest.approx(80 / 270, abs=0.005)
    # Among the far transitions the draw stays uniform.
    far = heavy.sample_indices(n, np.random.default_rng(2)).indices
    counts = np.bincount(far[~near[far]], minlength=t.num_states)[t.valid_indices]
    counts = counts[~near[t.valid_indices]]
    assert counts.std() / counts.mean() < 0.1
    # Weight 1 (the default) is the uniform draw itself, not merely one with the same law.
    same = GoalSampler(t, GoalSamplingConfig(hazard_oversample=1.0))
    np.testing.assert_array_equal(same.sample_indices(64, np.random.default_rng(3)).indices,
                                  plain.sample_indices(64, np.random.default_rng(3)).indices)
    with pytest.raises(QPRLError, match="hazard_oversample=0.5"):
        GoalSamplingConfig(hazard_oversample=0.5)

