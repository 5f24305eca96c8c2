"""The safety layer: the constraint-cost critic Q_c as a learner, and the run-time shield that
filters any policy's actions through it.

The shield's rule is checked exactly against a critic written out by hand (an analytic Q_c, so
"unsafe" is known for every action); the learned critic is trained on a tiny real PointMaze
dataset and must score the logged hazard entries above the rest.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st

from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.shield import ShieldConfig, ShieldedPolicy, choose_safe
from qprl_offline.learners.constraint_critic import ConstraintCritic

sys.path.insert(0, str(Path(__file__).parent))


class RightIsUnsafe:
    """Q_c = 1 for actions pushing right harder than 0.2, else 0: a wall of hazard to the
    right of every state."""

    def constraint_values(self, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
        return (np.asarray(actions)[..., 0] > 0.2).astype(np.float64)


class PushRight:
    """A policy that always heads right (into the 'hazard')."""

    def __init__(self, push: float = 0.9) -> None:
        self.push = push

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return np.tile([self.push, 0.3], (len(observation), 1))


def test_choose_safe_by_hand() -> None:
    actions = np.array([[[0.0, 0.0], [1.0, 0.0], [0.1, 0.0], [-1.0, 0.0]]] * 3)
    values = np.array([
        [0.05, 0.0, 0.0, 0.0],  # policy safe: keep it
        [0.9, 0.0, 0.0, 0.5],   # unsafe: nearest safe candidate is index 2 (0.1 away)
        [0.9, 0.7, 0.8, 0.6],   # nothing safe: the lowest value, index 3
    ])
    np.testing.assert_array_equal(choose_safe(actions, values, delta=0.1), [0, 2, 3])


@settings(max_examples=60, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(1, 12), k=st.integers(1, 16),
       delta=st.floats(0.0, 1.0))
def test_never_an_unsafe_choice_while_a_safe_one_exists(seed: int, n: int, k: int,
                                                        delta: float) -> None:
    rng = np.random.default_rng(seed)
    actions = rng.uniform(-1, 1, (n, k, 2))
    values = rng.uniform(0, 1, (n, k))
    pick = choose_safe(actions, values, delta)
    chosen = values[np.arange(n), pick]
    has_safe = (values <= delta).any(1)
    assert (chosen[has_safe] <= delta).all()
    assert (chosen[~has_safe] == values[~has_safe].min(1)).all()
    keep = values[:, 0] <= delta
    assert (pick[keep] == 0).all()  # a safe policy action is never replaced


def test_the_shield_replaces_only_unsafe_actions() -> None:
    obs, goals = np.zeros((64, 4)), np.zeros((64, 2))
    shielded = ShieldedPolicy(PushRight(), RightIsUnsafe(), ShieldConfig(delta=0.5, seed=1))
    out = shielded.act(obs, goals)
    assert shielded.interventions.all()
    assert (RightIsUnsafe().constraint_values(obs, out) <= 0.5).all()
    assert np.abs(out).max() <= 1.0
    # a safe policy passes through untouched, bit for bit
    calm = ShieldedPolicy(PushRight(0.1), RightIsUnsafe(), ShieldConfig(delta=0.5))
    np.testing.assert_array_equal(calm.act(obs, goals), PushRight(0.1).act(obs, goals))
    assert not calm.interventions.any()
    # delta 1 accepts everything: the shield is off in effect
    off = ShieldedPolicy(PushRight(), RightIsUnsafe(), ShieldConfig(delta=1.0))
    np.testing.assert_array_equal(off.act(obs, goals), PushRight().act(obs, goals))
    summary = shielded.summary()
    assert summary["steps"] == 64 and summary["intervention_rate"] == 1.0
    # same seed, same candidates
    again = ShieldedPolicy(PushRight(), RightIsUnsafe(), ShieldConfig(delta=0.5, seed=1))
    np.testing.assert_array_equal(again.act(obs, goals), out)


def test_choose_safe_follows_a_given_rank() -> None:
    # four one-hot moves after the policy's own: every alternative is equally far from it,
    # so only the rank (lower first) can say which safe move comes next
    cand = np.concatenate([np.eye(4)[[1]], np.eye(4)])[None].repeat(2, 0)
    values = np.array([[0.9, 0.0, 0.9, 0.0, 0.0],
                       [0.0, 0.0, 0.0, 0.0, 0.0]])
    rank = np.array([[-np.inf, -0.1, -0.6, -0.05, -0.25],
                     [-np.inf, -0.1, -0.6, -0.05, -0.25]])
    np.testing.assert_array_equal(choose_safe(cand, values, 0.1), [1, 0])  # index order
    np.testing.assert_array_equal(choose_safe(cand, values, 0.1, rank), [4, 0])


class MovesRight:
    """A greedy discrete policy over (up, right, down, left) that always moves right."""

    def __init__(self) -> None:
        from qprl_offline.models.actions import ActionSpace

        self.action_space = ActionSpace("discrete", 4)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return np.full(len(observation), 1)


class PrefersRight(MovesRight):
    """... and ranks its moves right > down > left > up."""

    def action_preferences(self, observation: np.ndarray, desired_goal: np.ndarray
                           ) -> np.ndarray:
        return np.tile([0.05, 0.6, 0.25, 0.1], (len(observation), 1))


class RightMoveIsUnsafe:
    """Q_c = 1 for the move right (index 1) and for down where the first feature is > 0."""

    def constraint_values(self, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
        index = np.asarray(actions).argmax(-1)
        down_unsafe = (np.asarray(observations)[:, :1] > 0) & (index == 2)
        return ((index == 1) | down_unsafe).astype(np.float64)


def test_a_discrete_shield_takes_the_policys_next_preferred_safe_move() -> None:
    obs, goals = np.array([[-1.0, 0.0], [1.0, 0.0]]), np.zeros((2, 2))
    shielded = ShieldedPolicy(PrefersRight(), RightMoveIsUnsafe(), ShieldConfig(delta=0.5))
    # right is blocked everywhere: down where it is safe, else left (never up, index 0)
    np.testing.assert_array_equal(shielded.act(obs, goals), [2, 3])
    assert shielded.interventions.all()
    # a policy that ranks nothing gets the first safe move in index order: up, every time
    blind = ShieldedPolicy(MovesRight(), RightMoveIsUnsafe(), ShieldConfig(delta=0.5))
    np.testing.assert_array_equal(blind.act(obs, goals), [0, 0])


def test_shield_refusals_are_clear() -> None:
    with pytest.raises(QPRLError, match="no constraint-cost critic"):
        ShieldedPolicy(PushRight(), object())
    with pytest.raises(QPRLError, match="--shield-delta"):
        ShieldConfig(delta=2.0)
    with pytest.raises(QPRLError, match="--shield-candidates"):
        ShieldConfig(candidates=0)


# ---------------------------------------------------------------------- the learned critic


@pytest.fixture(scope="module")
def hazard_data(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    from helpers_data import build_tiny_pointmaze

    root = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        _, dataset_id = build_tiny_pointmaze(steps=6000)
    return root, dataset_id


def small_critic(dm: GoalDataModule, seed: int = 0) -> ConstraintCritic:
    return ConstraintCritic.from_datamodule(dm, critic={"hidden": [64, 64]}, seed=seed)


@pytest.mark.integration
def test_the_critic_learns_where_the_logged_entries_are(
        hazard_data: tuple[Path, str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    root, dataset_id = hazard_data
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    dm = GoalDataModule(dataset_id, batch_size=128, hazard_oversample=10.0, hazard_window=10)
    dm.setup()
    t = dm.train_transitions
    assert t.hazard_entries.sum() > 0
    model = small_critic(dm)
    opt = model.configure_optimizers()
    before = {n: p.detach().clone() for n, p in model.named_parameters()}
    rng = np.random.default_rng(0)
    for step in range(600):
        terms, _ = model.compute_losses(dm.sample(rng))
        opt.zero_grad()
        sum(terms.values()).backward()
        opt.step()
        model.after_update()
        if step == 0:  # one step moves every trainable parameter (and the target, by Polyak)
            changed = {n for n, p in model.named_parameters()
                       if not torch.equal(p.detach(), before[n])}
            assert changed == set(before)
    entry = t.hazard_entries.astype(bool)
    values = model.constraint_values(t.observations, t.actions)
    assert values.shape == (len(entry),) and ((0 <= values) & (values <= 1)).all()
    assert values[entry].mean() > 5 * values[~entry].mean()
    # (N, K, A) candidates score row by row
    cand = np.stack([t.actions[:5], -t.actions[:5]], 1)
    assert model.constraint_values(t.observations[:5], cand).shape == (5, 2)
    with pytest.raises(QPRLError, match="not a policy"):
        model.act(t.observations[:2], t.observations[:2, :2])
    # round trip through a weights_only checkpoint
    path = tmp_path / "qc.ckpt"
    torch.save({"state_dict": model.state_dict(),
                "hyper_parameters": dict(model.hparams)}, path)
    payload = torch.load(path, weights_only=True)
    again = ConstraintCritic(**{k: v for k, v in payload["hyper_parameters"].items()})
    again.load_state_dict(payload["state_dict"])
    np.testing.assert_allclose(again.constraint_values(t.observations[:50], t.actions[:50]),
                               values[:50], rtol=1e-6)


def test_a_dataset_without_hazard_flags_is_refused() -> None:
    from qprl_offline.data.batch import GoalBatch
    from qprl_offline.learners.base import make_spec

    spec = make_spec(obs_dim=4, action_dim=2, goal_dims=[0, 1])
    model = ConstraintCritic(critic={"hidden": [8]}, spec=spec)
    n = 4
    batch = GoalBatch(
        observations=torch.zeros(n, 4), actions=torch.zeros(n, 2),
        next_observations=torch.zeros(n, 4), costs=torch.ones(n), goals=torch.zeros(n, 4),
        goal_costs=torch.zeros(n), goal_in_trajectory=torch.zeros(n, dtype=torch.bool),
        random_goals=torch.zeros(n, 4),
    )
    with pytest.raises(QPRLError, match="needs hazard flags"):
        model.compute_losses(batch)
