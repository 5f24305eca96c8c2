"""QPRL as a LightningModule: updates, seeding, Lightning runs, checkpoints, bad input."""

from __future__ import annotations

import csv
import dataclasses
import sys
from pathlib import Path

import lightning as L
import numpy as np
import pytest
import torch
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.loggers import CSVLogger

from qprl_offline.data.batch import GoalBatch
from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.callback import averaged_weights
from qprl_offline.learners.base import FrozenView, make_spec
from qprl_offline.learners.qprl import QPRL

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs

sys.path.insert(0, str(Path(__file__).parent))
from helpers_data import build_tiny_pointmaze  # noqa: E402

SMALL = {
    "latent_dim": 32,
    "encoder_hidden": [64, 64],
    "transition_hidden": [64],
    "potential_hidden": [64],
    "head_dim": 32,
    "head_components": 4,
    "head_hidden": [64],
    "actor_hidden": [64, 64],
}
QUIET = {
    "accelerator": "cpu",
    "enable_progress_bar": False,
    "enable_model_summary": False,
}


def synthetic_batch(n: int = 32, seed: int = 0, obs_dim: int = 4, act_dim: int = 2) -> GoalBatch:
    g = torch.Generator().manual_seed(seed)

    def r(*shape: int) -> torch.Tensor:
        return torch.randn(*shape, generator=g)

    return GoalBatch(
        observations=r(n, obs_dim),
        actions=r(n, act_dim).clamp(-1, 1),
        next_observations=r(n, obs_dim),
        costs=r(n).abs() + 0.1,
        goals=r(n, obs_dim),
        goal_costs=r(n).abs() * 5,
        goal_in_trajectory=torch.rand(n, generator=g) < 0.5,
        random_goals=r(n, obs_dim),
    )


def small_model(**overrides) -> QPRL:
    return QPRL(spec=make_spec(4, 2, [0, 1]), network=SMALL, **overrides)


def plain_step(model: QPRL, opt: torch.optim.Optimizer, batch: GoalBatch) -> dict[str, float]:
    terms, metrics = model.compute_losses(batch)
    opt.zero_grad(set_to_none=True)
    sum(terms.values()).backward()
    model.apply_update(opt)
    return {k: float(v) for k, v in metrics.items()}


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    root = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        ids = build_tiny_pointmaze(steps=2000, seed=0)
    return root, ids[1]


@pytest.fixture
def tiny_dm(tiny_dataset: tuple[Path, str], monkeypatch: pytest.MonkeyPatch) -> GoalDataModule:
    root, dataset_id = tiny_dataset
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    return GoalDataModule(dataset_id, batch_size=64, steps_per_epoch=50, seed=0)


# ---------------------------------------------------------------------- no data needed


def test_one_step_changes_every_trainable_parameter() -> None:
    model = small_model()
    opt = model.configure_optimizers()
    before = {n: p.detach().clone() for n, p in model.named_parameters()}
    buffers = {n: b.clone() for n, b in model.named_buffers()}
    plain_step(model, opt, synthetic_batch())
    unchanged = [n for n, p in model.named_parameters() if torch.equal(p, before[n])]
    assert unchanged == []
    assert all(torch.equal(b, buffers[n]) for n, b in model.named_buffers())


def test_actor_loss_does_not_train_the_critic() -> None:
    model = small_model(
        dynamics={"weight": 0.0},
        critic={
            "push_weight": 0.0,
            "constraint": False,
            "trajectory": "off",
            "nonnegativity_weight": 0.0,
            "tiebreak_weight": 0.0,
        },
    )
    terms, _ = model.compute_losses(synthetic_batch())
    terms["actor"].backward()
    critic_grads = [p.grad for m in model.critic_modules() for p in m.parameters()]
    assert all(g is None for g in critic_grads)
    assert all(p.grad is not None for p in model.actor.parameters())



def test_frozen_view_passes_gradients_to_inputs_not_parameters() -> None:
    lin = torch.nn.Linear(2, 1, bias=False)
    with torch.no_grad():
        lin.weight.copy_(torch.tensor([[3.0, -2.0]]))
    x = torch.tensor([[1.0, 1.0]], requires_grad=True)
    FrozenView(lin)(x).sum().backward()
    assert x.grad.tolist() == [[3.0, -2.0]]  # d(3 x1 - 2 x2)/dx
    assert lin.weight.grad is None
    assert [n for n, _ in lin.named_parameters()] == ["weight"]  # the parameter is back


def test_compiled_losses_match_eager_in_one_graph() -> None:
    """``optim.compile`` traces a step's losses whole (the actor's frozen critic included) and
    gives the eager losses and gradients; checkpoints keep the same keys."""
    batch = synthetic_batch()
    eager, compiled = small_model(), small_model(optim={"compile": True})
    explained = torch._dynamo.explain(eager.compute_losses)(batch)
    assert (explained.graph_count, explained.graph_break_count) == (1, 0)
    grads = []
    for model in (eager, compiled):
        terms, _ = model.compute_losses(batch)
        sum(terms.values()).backward()
        grads.append({n: p.grad for n, p in model.named_parameters() if p.grad is not None})
        grads[-1]["loss"] = sum(terms.values()).detach()
    assert grads[0].keys() == grads[1].keys()
    for name, g in grads[0].items():
        torch.testing.assert_close(grads[1][name], g, rtol=1e-4, atol=1e-5, msg=name)
    assert eager.state_dict().keys() == compiled.state_dict().keys()

def test_same_seed_same_losses_and_another_seed_differs() -> None:
    def run(seed: int) -> list[dict[str, float]]:
        model = small_model(seed=seed)
        opt = model.configure_optimizers()
        return [plain_step(model, opt, synthetic_batch(seed=k)) for k in range(3)]

    a, b, c = run(0), run(0), run(1)
    assert a == b
    assert a[-1]["critic/loss"] != c[-1]["critic/loss"]


@pytest.mark.parametrize(
    "ablation",
    [
        {"critic": {"constraint": False}},
        {"network": {**SMALL, "head": "metric"}},
        {"network": {**SMALL, "linear_potential": True}},
        {"actor": {"lyapunov": False, "lyapunov_epsilon": -1.0}},
        {"network": {**SMALL, "head": "mrn"}},
    ],
)
def test_each_ablation_is_a_config_switch_that_trains(ablation: dict) -> None:
    model = QPRL(spec=make_spec(4, 2, [0, 1]), **{"network": SMALL, **ablation})
    opt = model.configure_optimizers()
    terms, metrics = model.compute_losses(synthetic_batch())
    if "critic" in ablation:
        assert terms["local"].item() == 0.0  # no local constraint, no multiplier ascent on it
    if "actor" in ablation:
        assert "lagrange/lyapunov" in metrics  # still logged, but not in the actor's loss
        with_layer = small_model(actor={"lyapunov_epsilon": -1.0})  # every step breaks it
        with_layer.load_state_dict(model.state_dict())
        t_with, _ = with_layer.compute_losses(synthetic_batch())
        assert t_with["actor"].item() > terms["actor"].item()
    before = [p.detach().clone() for p in model.actor.parameters()]
    opt.zero_grad()
    sum(terms.values()).backward()
    model.apply_update(opt)
    assert any(not torch.equal(a, b) for a, b in zip(before, model.actor.parameters(), strict=True))


def test_quasimetric_dynamics_term_measures_the_prediction_error_with_d() -> None:
    batch = synthetic_batch()
    plain = small_model()
    model = small_model(dynamics={"quasimetric_weight": 2.0})
    model.load_state_dict(plain.state_dict())
    terms, metrics = model.compute_losses(batch)
    assert "dynamics_quasimetric" not in plain.compute_losses(batch)[0]
    with torch.no_grad():
        z_s, z_n = model.encoder(batch.observations), model.encoder(batch.next_observations)
        z_pred = model.transition(z_s, batch.actions)
        there = model.latent_distance(z_pred, z_n)
        back = model.latent_distance(z_n, z_pred)
    expected = ((there.square() + back.square()).mean() / 2).item()
    assert metrics["dynamics/quasimetric/loss"].item() == pytest.approx(expected, rel=1e-5)
    assert terms["dynamics_quasimetric"].item() == pytest.approx(2.0 * expected, rel=1e-5)
    terms["dynamics_quasimetric"].backward()
    assert all(p.grad is not None for p in model.transition.parameters())
    assert all(p.grad is None for p in model.actor.parameters())
    with pytest.raises(QPRLError, match="quasimetric_weight"):
        small_model(dynamics={"quasimetric_weight": -1.0})


def test_the_lyapunov_layer_on_the_constraint_cost_critic() -> None:
    batch = synthetic_batch()
    entries = torch.zeros(batch.batch_size, dtype=torch.bool)
    entries[:4] = True
    batch = dataclasses.replace(batch, hazard_entries=entries)
    model = small_model(actor={"lyapunov_signal": "constraint_critic", "constraint_delta": 0.0},
                        safety={"hidden": [32]})
    assert model.constraint is not None and small_model().constraint is None
    opt = model.configure_optimizers()
    before = {n: p.detach().clone() for n, p in model.named_parameters()}
    terms, metrics = model.compute_losses(batch)
    assert "constraint" in terms and "safety/q_entry_mean" in metrics
    # the actor's penalty goes through Q_c (delta 0: every action breaks it) but trains
    # neither Q_c nor the critic
    terms["actor"].backward()
    assert all(p.grad is None for p in model.constraint.parameters())
    assert all(p.grad is not None for p in model.actor.parameters())
    opt.zero_grad()
    plain_step(model, opt, batch)
    unchanged = [n for n, p in model.named_parameters() if torch.equal(p, before[n])]
    assert unchanged == []
    values = model.constraint_values(np.zeros((3, 4)), np.zeros((3, 5, 2)))
    assert values.shape == (3, 5) and ((values >= 0) & (values <= 1)).all()
    with pytest.raises(QPRLError, match="no constraint-cost critic"):
        small_model().constraint_values(np.zeros((1, 4)), np.zeros((1, 2)))
    with pytest.raises(QPRLError, match="lyapunov_signal"):
        small_model(actor={"lyapunov_signal": "phi"})
    with pytest.raises(QPRLError, match="needs hazard flags"):
        model.compute_losses(synthetic_batch())


def test_config_sections_accept_dicts_and_reject_unknown_keys() -> None:
    model = small_model(critic={"epsilon": 0.1}, actor={"lyapunov": False})
    assert model.config.critic.epsilon == 0.1 and not model.config.actor.lyapunov
    assert model.hparams["critic"]["epsilon"] == 0.1
    with pytest.raises(QPRLError, match=r"critic\.epsilonn"):
        small_model(critic={"epsilonn": 0.1})
    with pytest.raises(QPRLError, match="trajectory"):
        small_model(critic={"trajectory": "sideways"})
    with pytest.raises(QPRLError, match="spec=None"):
        QPRL()


def test_act_follows_the_goal_policy_protocol() -> None:
    model = small_model()
    obs = np.zeros((5, 4), dtype=np.float32)
    goals = np.ones((5, 2), dtype=np.float32)
    actions = model.act(obs, goals)
    assert actions.shape == (5, 2) and actions.dtype == np.float32
    assert np.all(np.abs(actions) <= 1)
    assert model.act(obs[0], goals[0]).shape == (2,)
    with pytest.raises(QPRLError, match=r"observations \(N, 4\) and desired goals \(N, 2\)"):
        model.act(np.zeros((5, 6)), goals)


def test_shield_takes_safe_lowest_distance_candidates_or_the_least_violating() -> None:
    model = small_model(shield={"candidates": 8, "noise_std": 0.5, "prefer_policy": False})
    batch = synthetic_batch(64)
    actions, info = model.shielded_actions(batch.observations, batch.goals)
    assert torch.equal(info["candidates"][:, 0], model.actor(batch.observations, batch.goals))
    rows = torch.arange(64)
    assert torch.equal(actions, info["candidates"][rows, info["choice"]])
    # Recompute the chosen action's next potential independently of the shield's tensors.
    with torch.no_grad():
        z = model.encoder(batch.observations)
        phi_next = model.potential(model.transition(z, actions))
        chosen_excess = phi_next - model.potential(z) - model.config.actor.lyapunov_epsilon
    safe = info["excess"] <= 0
    some = info["any_safe"]
    assert bool(some.any()) and bool((chosen_excess[some] <= 1e-4).all())
    masked = torch.where(safe, info["distance"], torch.full_like(info["distance"], float("inf")))
    assert torch.equal(info["choice"][some], masked.argmin(1)[some])

    # As a pure safety filter (the default) the policy's action is kept wherever it is safe.
    filt = small_model(shield={"candidates": 8, "noise_std": 0.5})
    filt.load_state_dict(model.state_dict())
    _, info = filt.shielded_actions(batch.observations, batch.goals)
    keep = info["policy_safe"]
    assert bool(keep.any()) and bool((info["choice"][keep] == 0).all())
    replaced = info["any_safe"] & ~keep
    assert bool((info["excess"][replaced, info["choice"][replaced]] <= 0).all())

    # With a very negative eps_L nothing is safe: the least violating candidate is taken.
    strict = small_model(
        shield={"candidates": 8, "noise_std": 0.5}, actor={"lyapunov_epsilon": -1e6}
    )
    strict.load_state_dict(model.state_dict())
    actions, info = strict.shielded_actions(batch.observations, batch.goals)
    assert not bool(info["any_safe"].any())
    assert torch.equal(info["choice"], info["excess"].argmin(1))
    out = strict.act(batch.observations.numpy(), batch.goals[:, :2].numpy(), shield=True)
    assert out.shape == (64, 2)


# ---------------------------------------------------------------------- with a tiny real dataset


def test_from_datamodule_takes_dims_goal_lifting_and_stats(tiny_dm: GoalDataModule) -> None:
    model = QPRL.from_datamodule(tiny_dm, network=SMALL)
    assert model.spec["obs_dim"] == 4 and model.spec["goal_dims"] == [0, 1]
    assert np.allclose(model.encoder.normalizer.mean.numpy(), tiny_dm.obs_mean)
    assert np.allclose(model.goal_template.numpy(), tiny_dm.goal_template)
    goal = np.array([[0.5, -0.5]], dtype=np.float32)
    assert np.allclose(model.lift_goals(torch.from_numpy(goal)).numpy(), tiny_dm.lift_goals(goal))
    assert model.spec["step_cost"] > 0
    with pytest.raises(QPRLError, match="unknown argument"):
        QPRL.from_datamodule(tiny_dm, crtic={})


def test_fast_dev_run_on_a_tiny_dataset(
    tiny_dataset: tuple[Path, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tiny_dataset[0]))
    dm = GoalDataModule(tiny_dataset[1], batch_size=64, val_fraction=0.2, val_batches=2)
    model = QPRL.from_datamodule(dm, network=SMALL)
    trainer = L.Trainer(fast_dev_run=3, default_root_dir=tmp_path, **QUIET)
    trainer.fit(model, dm)
    assert trainer.global_step == 3
    assert "val/critic/loss" in trainer.callback_metrics  # validation ran on held-out episodes


def test_checkpoint_round_trip_gives_the_same_actions(
    tiny_dm: GoalDataModule, tmp_path: Path
) -> None:
    model = QPRL.from_datamodule(tiny_dm, network=SMALL)
    ckpt = ModelCheckpoint(dirpath=tmp_path / "ckpt", save_last=True, every_n_train_steps=5)
    trainer = L.Trainer(
        max_steps=10, default_root_dir=tmp_path, callbacks=[ckpt], logger=False, **QUIET
    )
    trainer.fit(model, tiny_dm)
    path = tmp_path / "ckpt" / "last.ckpt"
    payload = torch.load(path, map_location="cpu", weights_only=True)
    assert payload["qprl"]["learner"] == "qprl" and payload["global_step"] == 10
    assert payload["hyper_parameters"]["spec"]["dataset_id"] == tiny_dm.dataset_id

    loaded = QPRL.load(path)
    obs = tiny_dm.train_transitions.observations[:20]
    goals = tiny_dm.train_transitions.observations[20:40, :2]
    assert np.array_equal(model.act(obs, goals), loaded.act(obs, goals))
    assert np.array_equal(model.act(obs, goals, shield=True), loaded.act(obs, goals, shield=True))
    assert np.allclose(
        model.distance(obs, tiny_dm.lift_goals(goals)),
        loaded.distance(obs, tiny_dm.lift_goals(goals)),
    )

    with pytest.raises(QPRLError, match="does not exist"):
        QPRL.load(tmp_path / "nope.ckpt")
    (tmp_path / "junk.ckpt").write_bytes(b"not a checkpoint")
    with pytest.raises(QPRLError, match="could not be read"):
        QPRL.load(tmp_path / "junk.ckpt")


def test_a_short_cpu_run_lowers_the_losses(tiny_dm: GoalDataModule, tmp_path: Path) -> None:
    torch.manual_seed(0)
    model = QPRL.from_datamodule(
        tiny_dm, network=SMALL, optim={"critic_lr": 1e-3, "actor_lr": 1e-3}
    )
    logger = CSVLogger(tmp_path, name="short")
    trainer = L.Trainer(
        max_steps=150, logger=logger, log_every_n_steps=10, enable_checkpointing=False, **QUIET
    )
    trainer.fit(model, tiny_dm)
    rows = list(csv.DictReader(open(Path(logger.log_dir) / "metrics.csv")))
    first, last = rows[0], rows[-1]
    for key in ("critic/push", "critic/loss", "actor/bc_mse"):
        assert float(last[key]) < float(first[key]), key
    assert float(last["critic/d_random_mean"]) > 5 * float(first["critic/d_random_mean"])
    assert float(last["lagrange/local"]) > float(first["lagrange/local"])  # ascent while violated


def test_dimension_mismatch_between_model_and_data_is_a_clear_error(
    tiny_dm: GoalDataModule, tmp_path: Path
) -> None:
    model = QPRL(spec=make_spec(6, 2, [0, 1]), network=SMALL)
    with pytest.raises(
        QPRLError,
        match=r"obs_dim=6.*dataset qprl/pointmaze-umaze-asym-v0.*"
        r"obs_dim=4",
    ):
        model.check_compatible(tiny_dm)
    trainer = L.Trainer(max_steps=1, default_root_dir=tmp_path, logger=False, **QUIET)
    with pytest.raises(QPRLError, match="Dimension mismatch"):
        trainer.fit(model, tiny_dm)


def test_a_nan_loss_stops_training_naming_loss_and_step(
    tiny_dm: GoalDataModule, tmp_path: Path
) -> None:
    # An absurd learning rate overflows the weights after a few steps.
    model = QPRL.from_datamodule(tiny_dm, network=SMALL, optim={"critic_lr": 1e30})
    ckpt = ModelCheckpoint(dirpath=tmp_path / "ckpt", save_last=True, every_n_train_steps=1)
    trainer = L.Trainer(max_steps=50, callbacks=[ckpt], logger=False, **QUIET)
    with pytest.raises(QPRLError, match=r"loss '\w+' became (nan|inf|-inf) at step \d+"):
        trainer.fit(model, tiny_dm)
    # The failing step did not update the weights, and the last checkpoint still loads.
    assert all(torch.isfinite(p).all() for p in model.parameters())
    assert (tmp_path / "ckpt" / "last.ckpt").is_file()
    QPRL.load(tmp_path / "ckpt" / "last.ckpt")


def test_the_weight_average_is_what_checkpoints_and_periodic_evaluations_hold(
    tiny_dataset: tuple[Path, str], tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """optim.ema_decay: checkpoints hold decay * average + (1 - decay) * weights after every
    step (the first step copied), training itself is the same run as without it, and
    ``averaged_weights`` swaps the average in for a block and back out."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tiny_dataset[0]))
    decay = 0.5

    class Watch(L.Callback):
        def __init__(self) -> None:
            self.trained: list[dict[str, torch.Tensor]] = []
            self.inside: dict[str, torch.Tensor] = {}
            self.after: dict[str, torch.Tensor] = {}

        def on_train_batch_start(self, trainer, pl_module, batch, batch_idx) -> None:
            if batch_idx == 2:  # the average has taken steps 1 and 2
                with averaged_weights(trainer, pl_module):
                    self.inside = snapshot(pl_module)
                self.after = snapshot(pl_module)

        def on_train_batch_end(self, trainer, pl_module, *args) -> None:
            self.trained.append(snapshot(pl_module))

    def snapshot(module: L.LightningModule) -> dict[str, torch.Tensor]:
        return {k: v.detach().clone() for k, v in module.named_parameters()}

    def fit(ema: float, folder: str) -> Watch:
        dm = GoalDataModule(tiny_dataset[1], batch_size=64, steps_per_epoch=50, seed=0)
        model = QPRL.from_datamodule(dm, network=SMALL, seed=0, optim={"ema_decay": ema})
        watch = Watch()
        ckpt = ModelCheckpoint(dirpath=tmp_path / folder, save_last=True, every_n_train_steps=3)
        trainer = L.Trainer(max_steps=3, default_root_dir=tmp_path, callbacks=[watch, ckpt],
                            logger=False, **QUIET)
        trainer.fit(model, dm)
        return watch

    plain, averaged = fit(0.0, "plain"), fit(decay, "ema")
    p1, p2, p3 = averaged.trained
    for name, value in plain.trained[-1].items():  # training is unchanged by the average
        assert torch.equal(value, p3[name]), name
    payload = torch.load(tmp_path / "ema" / "last.ckpt", map_location="cpu", weights_only=True)
    some_change = False
    for name in p1:
        average = decay * (decay * p1[name] + (1 - decay) * p2[name]) + (1 - decay) * p3[name]
        assert torch.allclose(payload["state_dict"][name], average, atol=1e-6), name
        assert torch.equal(payload["current_model_state"][name], p3[name]), name
        assert torch.allclose(averaged.inside[name], decay * p1[name] + (1 - decay) * p2[name],
                              atol=1e-6), name
        assert torch.equal(averaged.after[name], p2[name]), name
        some_change |= not torch.allclose(average, p3[name])
    assert some_change  # the average is not the last weights
    assert QPRL.load(tmp_path / "ema" / "last.ckpt").config.optim.ema_decay == decay
    with pytest.raises(QPRLError, match="ema_decay"):
        small_model(optim={"ema_decay": 1.0})
