"""Discrete action spaces: one vector form for every learner (``models.actions``).

The space's encoding, greedy decoding and expectation by hand; cross-entropy behaviour
cloning by hand; and for every learner on a Discrete spec: one step changes every trainable
parameter, ``act`` returns valid action indices, the value a discrete actor maximises is the
expectation over its actions, and a checkpoint round-trips with ``weights_only=True``.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
import pytest
import torch

from qprl_offline.data.batch import GoalBatch
from qprl_offline.errors import QPRLError
from qprl_offline.learners.base import make_spec, validate_spec
from qprl_offline.learners.crl import CRL
from qprl_offline.learners.ddpg_her import DDPGHER
from qprl_offline.learners.gcbc import GCBC
from qprl_offline.learners.losses import bc_error, behaviour_cloning_loss
from qprl_offline.learners.qprl import QPRL
from qprl_offline.learners.qrl import QRL
from qprl_offline.learners.sac_her import SACHER
from qprl_offline.models.actions import ActionSpace
from qprl_offline.models.networks import CategoricalGoalActor

N_ACTIONS = 3
LATENT = {"latent_dim": 16, "encoder_hidden": [32], "transition_hidden": [32],
          "head_dim": 16, "head_components": 4, "head_hidden": [32], "actor_hidden": [32]}
SMALL: dict[str, tuple[type, dict[str, Any]]] = {
    "qprl": (QPRL, {"network": {**LATENT, "potential_hidden": [32]}}),
    "qrl": (QRL, {"network": LATENT}),
    "crl": (CRL, {"network": {"latent_dim": 16, "critic_hidden": [32], "actor_hidden": [32]}}),
    "ddpg_her": (DDPGHER, {"network": {"critic_hidden": [32], "actor_hidden": [32]},
                           "her": {"success_threshold": 0.5}}),
    "sac_her": (SACHER, {"network": {"critic_hidden": [32], "actor_hidden": [32]},
                         "her": {"success_threshold": 0.5}}),
    "gcbc": (GCBC, {"network": {"actor_hidden": [32]}}),
}
METHODS = sorted(SMALL)


def discrete_model(method: str, seed: int = 0) -> Any:
    cls, kwargs = SMALL[method]
    return cls(spec=make_spec(4, N_ACTIONS, [0, 1], discrete=True), seed=seed, **kwargs)


def discrete_batch(n: int = 32, seed: int = 0) -> GoalBatch:
    g = torch.Generator().manual_seed(seed)

    def r(*shape: int) -> torch.Tensor:
        return torch.randn(*shape, generator=g)

    index = torch.randint(0, N_ACTIONS, (n,), generator=g)
    return GoalBatch(
        observations=r(n, 4),
        actions=torch.nn.functional.one_hot(index, N_ACTIONS).float(),
        next_observations=r(n, 4),
        costs=r(n).abs() + 0.1,
        goals=r(n, 4),
        goal_costs=r(n).abs() * 5,
        goal_in_trajectory=torch.rand(n, generator=g) < 0.6,
        random_goals=r(n, 4),
    )


# ---------------------------------------------------------------------- the space


def test_encode_one_hot_and_greedy_decode() -> None:
    space = ActionSpace("discrete", 4)
    assert np.array_equal(space.encode(np.array([2, 0, 3])),
                          np.array([[0, 0, 1, 0], [1, 0, 0, 0], [0, 0, 0, 1]], np.float32))
    assert np.array_equal(space.encode(np.array([[1.0], [2.0]])).argmax(1), [1, 2])
    decoded = space.to_env(np.array([[0.1, 0.7, 0.1, 0.1], [0.4, 0.0, 0.0, 0.6]]))
    assert decoded.dtype == np.int64 and decoded.tolist() == [1, 3]
    box = ActionSpace("box", 2)
    assert np.array_equal(box.to_env(np.array([[2.0, -0.5]])), [[1.0, -0.5]])


@pytest.mark.parametrize("bad", [[0, 4], [-1], [1.5], [np.nan]])
def test_an_action_outside_the_space_names_its_step(bad: list[float]) -> None:
    with pytest.raises(QPRLError, match=r"step \d+ holds action .* 0\.\.3"):
        ActionSpace("discrete", 4).encode(np.array(bad), "Dataset 'x', episode 0")


def test_from_gym_and_from_spec() -> None:
    assert ActionSpace.from_gym(gym.spaces.Discrete(5)) == ActionSpace("discrete", 5)
    assert ActionSpace.from_gym(gym.spaces.Box(-1, 1, (3,))) == ActionSpace("box", 3)
    with pytest.raises(QPRLError, match="MultiDiscrete"):
        ActionSpace.from_gym(gym.spaces.MultiDiscrete([2, 2]))
    with pytest.raises(QPRLError, match="starting at 1"):
        ActionSpace.from_gym(gym.spaces.Discrete(3, start=1))
    # A spec written before discrete actions is a box spec.
    old = {k: v for k, v in make_spec(4, 2, [0, 1]).items() if k != "action_space"}
    assert ActionSpace.from_spec(validate_spec(old)) == ActionSpace("box", 2)
    spec = make_spec(4, 3, [0, 1], discrete=True)
    assert spec["action_space"] == {"type": "discrete", "n": 3}
    with pytest.raises(QPRLError, match="needs action_dim 5"):
        validate_spec({**spec, "action_space": {"type": "discrete", "n": 5}})


def test_sampling_is_uniform_over_the_actions() -> None:
    draws = ActionSpace("discrete", 3).sample_env(np.random.default_rng(0), 3000)
    assert set(np.unique(draws)) == {0, 1, 2}
    assert np.allclose(np.bincount(draws) / 3000, 1 / 3, atol=0.03)


def test_expected_value_by_hand() -> None:
    space = ActionSpace("discrete", 3)
    probs = torch.tensor([[0.2, 0.3, 0.5], [1.0, 0.0, 0.0]])
    weights = torch.tensor([1.0, 10.0, 100.0])

    def value(a: torch.Tensor) -> torch.Tensor:  # a one-hot action's value is its weight
        return a @ weights + torch.tensor([0.0, 1.0])

    assert torch.allclose(space.expected(value, probs), torch.tensor([53.2, 2.0]))
    box = ActionSpace("box", 3)
    assert torch.allclose(box.expected(value, probs), value(probs))


def test_cross_entropy_behaviour_cloning_by_hand() -> None:
    probs = torch.tensor([[0.25, 0.25, 0.5], [0.1, 0.8, 0.1]])
    data = torch.tensor([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
    expected = torch.tensor([-math.log(0.5), -math.log(0.1)])
    assert torch.allclose(bc_error(probs, data, discrete=True), expected)
    loss, _ = behaviour_cloning_loss(probs, data, torch.tensor([True, False]), discrete=True)
    assert loss.item() == pytest.approx(math.log(2.0))
    # Box actions keep the squared error: |(0.25, 0.25, -0.5)|^2 = 0.375.
    assert bc_error(probs, data)[0].item() == pytest.approx(0.375)


def test_categorical_actor_gives_the_exact_discrete_sac_terms() -> None:
    actor = CategoricalGoalActor([0.0] * 4, [1.0] * 4, [0, 1], N_ACTIONS, [16])
    obs, goals = torch.randn(5, 4), torch.randn(5, 4)
    probs, log_prob, mode = actor.sample(obs, goals, torch.randn(5, N_ACTIONS))
    assert torch.allclose(probs.sum(-1), torch.ones(5)) and torch.equal(probs, mode)
    assert torch.allclose(log_prob, (probs * probs.log()).sum(-1), atol=1e-6)
    assert torch.allclose(actor(obs, goals), probs)
    assert (-log_prob <= math.log(N_ACTIONS) + 1e-6).all()  # entropy at most log n


# ---------------------------------------------------------------------- every learner


@pytest.mark.parametrize("method", METHODS)
def test_one_discrete_step_changes_every_trainable_parameter(method: str) -> None:
    model = discrete_model(method)
    before = {n: p.detach().clone() for n, p in model.named_parameters()}
    opt = model.configure_optimizers()
    terms, _ = model.compute_losses(discrete_batch())
    assert all(torch.isfinite(v) for v in terms.values())
    for o in opt if isinstance(opt, list) else [opt]:
        o.zero_grad()
    sum(terms.values()).backward()
    for o in opt if isinstance(opt, list) else [opt]:
        o.step()
    model.after_update()
    unchanged = [n for n, p in model.named_parameters() if torch.equal(p, before[n])]
    assert unchanged == []


@pytest.mark.parametrize("method", METHODS)
def test_discrete_act_returns_valid_action_indices(method: str) -> None:
    model = discrete_model(method)
    obs = np.random.default_rng(0).normal(size=(9, 4))
    actions = model.act(obs, obs[:, :2])
    assert actions.shape == (9,) and actions.dtype == np.int64
    assert set(actions.tolist()) <= set(range(N_ACTIONS))
    single = model.act(obs[0], obs[0, :2])
    assert single.shape == () and int(single) == actions[0]
    with torch.no_grad():
        probs = model.actor(torch.as_tensor(obs, dtype=torch.float32),
                            model.lift_goals(torch.as_tensor(obs[:, :2], dtype=torch.float32)))
    assert np.array_equal(actions, probs.argmax(-1).numpy())  # greedy acting


def test_a_discrete_actor_maximises_the_expected_critic_value() -> None:
    model = discrete_model("ddpg_her")
    batch = discrete_batch(n=8)
    probs = model.actor(batch.observations, batch.policy_goals)
    q_each = torch.stack(
        [model.critic(batch.observations, torch.eye(N_ACTIONS)[k].expand(8, -1),
                      batch.policy_goals).min(0).values for k in range(N_ACTIONS)], -1)
    assert torch.allclose(model.min_q(batch.observations, probs, batch.policy_goals),
                          (q_each * probs).sum(-1), atol=1e-6)


@pytest.mark.parametrize("method", METHODS)
def test_a_discrete_checkpoint_round_trips(method: str, tmp_path: Any) -> None:
    import lightning as L

    model = discrete_model(method)
    trainer = L.Trainer(max_steps=0, logger=False, accelerator="cpu",
                        enable_progress_bar=False, enable_model_summary=False)
    trainer.strategy.connect(model)
    path = tmp_path / "model.ckpt"
    trainer.save_checkpoint(path)
    payload = torch.load(path, map_location="cpu", weights_only=True)
    assert payload["hyper_parameters"]["spec"]["action_space"] == {"type": "discrete",
                                                                     "n": N_ACTIONS}
    loaded = type(model).load(path)
    assert loaded.action_space == ActionSpace("discrete", N_ACTIONS)
    obs = np.random.default_rng(1).normal(size=(6, 4))
    assert np.array_equal(loaded.act(obs, obs[:, :2]), model.act(obs, obs[:, :2]))


# ---------------------------------------------------------------------- the shields


def test_the_in_model_shield_picks_among_every_discrete_action() -> None:
    model = QPRL(spec=make_spec(4, N_ACTIONS, [0, 1], discrete=True), shield={"enabled": True},
                 **SMALL["qprl"][1])
    obs = torch.randn(6, 4)
    goals = model.lift_goals(torch.randn(6, 2))
    chosen, info = model.shielded_actions(obs, goals)
    assert info["candidates"].shape == (6, 1 + N_ACTIONS, N_ACTIONS)
    greedy = model.actor(obs, goals).argmax(-1)
    assert torch.equal(info["candidates"][:, 0].argmax(-1), greedy)
    assert torch.equal(chosen.sum(-1), torch.ones(6))  # one-hot vectors
    actions = model.act(obs.numpy(), goals[:, :2].numpy())
    assert actions.dtype == np.int64 and set(actions.tolist()) <= set(range(N_ACTIONS))


def test_the_q_c_shield_replaces_an_unsafe_discrete_action_by_a_safe_one() -> None:
    from qprl_offline.evaluation.policies import ModelPolicy
    from qprl_offline.evaluation.shield import ShieldConfig, ShieldedPolicy
    from qprl_offline.learners.constraint_critic import ConstraintCritic

    spec = make_spec(4, N_ACTIONS, [0, 1], discrete=True)
    critic = ConstraintCritic(critic={"hidden": [8]}, spec=spec)
    policy = ModelPolicy(discrete_model("gcbc"))
    obs = np.random.default_rng(2).normal(size=(40, 4))
    values = critic.constraint_values(obs, np.broadcast_to(np.eye(N_ACTIONS), (40, 3, 3)))
    delta = float(np.median(values))  # about half of the actions are unsafe
    shielded = ShieldedPolicy(policy, critic, ShieldConfig(delta=delta))
    actions = shielded.act(obs, obs[:, :2])
    proposed = policy.act(obs, obs[:, :2])
    assert actions.dtype == np.int64 and actions.shape == (40,)
    rows = np.arange(40)
    kept_safe = values[rows, proposed] <= delta
    assert np.array_equal(actions[kept_safe], proposed[kept_safe])
    some_safe = (values <= delta).any(1)
    assert (values[rows, actions][some_safe] <= delta).all()
    assert np.array_equal(shielded.interventions, actions != proposed)
    assert 0 < shielded.interventions.sum() < 40


# ---------------------------------------------------------------------- end to end


@pytest.mark.integration
def test_gridworld_trains_and_evaluates_with_discrete_actions_through_the_cli(
    tmp_path: Any, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Build -> fit -> eval on the Discrete(4) GridWorld: the data module one-hot encodes the
    logged moves, the checkpoint records the space, and the evaluator steps the env with the
    greedy action indices."""
    import json

    import yaml

    from qprl_offline.cli import main as qprl
    from qprl_offline.data.datamodule import GoalDataModule
    from qprl_offline.data.recipes import REPO_ROOT

    monkeypatch.chdir(tmp_path)
    assert qprl(["dataset", "build", str(REPO_ROOT / "datasets/gridworld.yaml"), "--steps",
                 "3000", "--workers", "1", "--no-progress"]) == 0
    dm = GoalDataModule("qprl/gridworld-asym-v0", batch_size=64)
    dm.setup("fit")
    actions = dm.train_transitions.actions[dm.train_transitions.valid_indices]
    assert dm.action_space == ActionSpace("discrete", 4) and actions.shape[1] == 4
    assert np.array_equal(actions.sum(1), np.ones(len(actions)))  # one-hot rows
    (tmp_path / "fit.yaml").write_text(yaml.safe_dump({
        "seed_everything": 0,
        "trainer": {"accelerator": "cpu", "devices": 1, "max_steps": 30,
                    "enable_progress_bar": False, "logger": False,
                    "callbacks": [{"class_path": "lightning.pytorch.callbacks.ModelCheckpoint",
                                   "init_args": {"dirpath": "ckpt", "save_last": True}}]},
        "model": {"class_path": "qprl_offline.learners.qprl.QPRL",
                  "init_args": SMALL["qprl"][1]},
        "data": {"dataset_id": "qprl/gridworld-asym-v0", "batch_size": 64,
                 "steps_per_epoch": 30},
    }))
    assert qprl(["fit", "--config", "fit.yaml"]) == 0
    payload = torch.load("ckpt/last.ckpt", map_location="cpu", weights_only=True)
    assert payload["hyper_parameters"]["spec"]["action_space"] == {"type": "discrete", "n": 4}
    assert qprl(["eval", "ckpt/last.ckpt", "--episodes", "1", "--out", "eval", "--quiet"]) == 0
    data = json.loads((tmp_path / "eval" / "results.json").read_text())
    assert data["overall"]["episodes"] == 6 and data["protocol"]["family"] == "gridworld"
    assert qprl(["eval", "random", "--cost", str(REPO_ROOT / "datasets/costs/gridworld-asym.yaml"),
                 "--episodes", "1", "--out", "random", "--quiet"]) == 0
    assert qprl(["eval", "ckpt/last.ckpt", "--episodes", "1", "--temperature", "0.5",
                 "--out", "sampled", "--quiet", "--no-reference"]) == 0
    sampled = json.loads((tmp_path / "sampled" / "results.json").read_text())
    assert "sampled at T=0.5" in sampled["policy"]
    # the planner's moves behind the Q_c shield: the shield scores every one of the 4 moves
    critic = yaml.safe_load((REPO_ROOT / "trainers/constraint-critic-gridworld.yaml").read_text())
    critic["trainer"].update(max_steps=30, enable_progress_bar=False, logger=False,
                             callbacks=[{"class_path": "lightning.pytorch.callbacks."
                                         "ModelCheckpoint", "init_args": {
                                             "dirpath": "critic", "save_last": True}}])
    critic["data"].update(batch_size=64, steps_per_epoch=30)
    (tmp_path / "critic.yaml").write_text(yaml.safe_dump(critic))
    assert qprl(["fit", "--config", "critic.yaml"]) == 0
    assert qprl(["eval", "ckpt/last.ckpt", "--episodes", "1", "--planner", "--landmarks", "40",
                 "--reach-steps", "2", "--shield-critic", "critic/last.ckpt", "--shield-delta",
                 "0.01", "--out", "planned", "--quiet", "--no-reference"]) == 0
    planned = json.loads((tmp_path / "planned" / "results.json").read_text())
    assert planned["policy"] == "QPRL + planner + Q_c shield"
    assert planned["timing"]["shield_steps"] == planned["timing"]["env_steps"] > 0
    # ... and behind the one-step lookahead through the logged moves, which no entry passes
    assert qprl(["eval", "ckpt/last.ckpt", "--episodes", "1", "--planner", "--landmarks", "40",
                 "--reach-steps", "2", "--break-loops", "--shield-lookahead", "1",
                 "--out", "looked", "--quiet", "--no-reference"]) == 0
    looked = json.loads((tmp_path / "looked" / "results.json").read_text())
    assert looked["policy"] == "QPRL + planner + one-step lookahead shield"
    assert looked["overall"]["hazard_entries"] == 0.0
    # a discrete move has no momentum to brake: a longer lookahead is refused in one paragraph
    assert qprl(["eval", "ckpt/last.ckpt", "--episodes", "1", "--shield-lookahead", "5",
                 "--out", "refused", "--quiet"]) != 0
    assert not (tmp_path / "refused").exists()


@pytest.mark.parametrize("method", ["qprl", "qrl"])
def test_acting_by_the_model_takes_the_action_whose_successor_is_nearest_the_goal(
        method: str) -> None:
    cls, kwargs = SMALL[method]
    spec = make_spec(4, N_ACTIONS, [0, 1], discrete=True)
    model = cls(spec=spec, actor={"act_by": "model"}, **kwargs)
    obs = torch.randn(7, 4)
    goals = model.lift_goals(torch.randn(7, 2))
    with torch.no_grad():
        chosen = model.act_states(obs, goals)
        d_each = torch.stack([
            model.latent_distance(model.transition(model.encoder(obs),
                                                   torch.eye(N_ACTIONS)[k].expand(7, -1)),
                                  model.encoder(goals)) for k in range(N_ACTIONS)], -1)
    assert torch.equal(chosen.argmax(-1), d_each.argmin(-1))
    with pytest.raises(QPRLError, match="act_by 'model' picks among a discrete"):
        cls(spec=make_spec(4, 2, [0, 1]), actor={"act_by": "model"}, **kwargs)
    with pytest.raises(QPRLError, match="act_by must be 'actor' or 'model'"):
        cls(spec=spec, actor={"act_by": "critic"}, **kwargs)


def test_sampling_discrete_actions_at_a_temperature() -> None:
    space = ActionSpace("discrete", 3)
    probs = np.tile([0.6, 0.3, 0.1], (20000, 1))
    rng = np.random.default_rng(0)
    freq = np.bincount(space.to_env(probs, 1.0, rng), minlength=3) / 20000
    assert np.allclose(freq, [0.6, 0.3, 0.1], atol=0.015)  # T = 1: the distribution itself
    sharp = np.array([0.36, 0.09, 0.01]) / 0.46  # T = 0.5: p^2, normalised
    freq = np.bincount(space.to_env(probs, 0.5, rng), minlength=3) / 20000
    assert np.allclose(freq, sharp, atol=0.015)
    assert (space.to_env(probs) == 0).all()  # T = 0: greedy
    with pytest.raises(QPRLError, match="needs a random generator"):
        space.to_env(probs, 1.0)


def test_a_model_samples_reproducibly_and_only_on_discrete_spaces() -> None:
    model = discrete_model("gcbc")
    obs = np.random.default_rng(3).normal(size=(400, 4))
    greedy = model.act(obs, obs[:, :2])
    model.sample_actions(1.0, seed=7)
    first = model.act(obs, obs[:, :2])
    model.sample_actions(1.0, seed=7)
    assert np.array_equal(model.act(obs, obs[:, :2]), first)  # same seed, same draws
    assert (first != greedy).any() and set(first.tolist()) <= set(range(N_ACTIONS))
    model.sample_actions(0.0)
    assert np.array_equal(model.act(obs, obs[:, :2]), greedy)
    box = GCBC(spec=make_spec(4, 2, [0, 1]), network={"actor_hidden": [8]})
    with pytest.raises(QPRLError, match="temperature applies to discrete actions only"):
        box.sample_actions(0.5)
