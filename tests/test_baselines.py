"""The baselines (QRL, CRL, DDPG+HER, SAC+HER, GCBC) and the QPRL ablation configs.

For every method: output shapes, one step updates every trainable parameter, the actor's loss
leaves the critic alone, same seed -> same losses, a short Lightning fit on a tiny real
PointMaze dataset lowers its loss, checkpoints round-trip with ``weights_only=True`` and load
through the evaluator. The shared pure losses are checked against hand-computed values.
"""

from __future__ import annotations

import csv
import importlib
import math
import sys
from pathlib import Path
from typing import Any

import lightning as L
import numpy as np
import pytest
import torch
import yaml
from lightning.pytorch.callbacks import ModelCheckpoint
from lightning.pytorch.loggers import CSVLogger

from qprl_offline.data.batch import GoalBatch
from qprl_offline.data.datamodule import GoalDataModule
from qprl_offline.errors import QPRLError
from qprl_offline.learners import losses as bc
from qprl_offline.learners.base import make_spec
from qprl_offline.learners.crl import CRL, contrastive_critic_loss
from qprl_offline.learners.ddpg_her import DDPGHER
from qprl_offline.learners.gcbc import GCBC
from qprl_offline.learners.losses import quasimetric_dynamics_loss
from qprl_offline.learners.qrl import QRL
from qprl_offline.learners.sac_her import SACHER
from qprl_offline.models.networks import SquashedGaussianGoalActor

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs

sys.path.insert(0, str(Path(__file__).parent))
from helpers_data import build_tiny_pointmaze  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
SMALL: dict[str, tuple[type, dict[str, Any]]] = {
    "qrl": (
        QRL,
        {
            "network": {
                "latent_dim": 32,
                "encoder_hidden": [64, 64],
                "transition_hidden": [64],
                "head_dim": 32,
                "head_components": 4,
                "head_hidden": [64],
                "actor_hidden": [64, 64],
            }
        },
    ),
    "crl": (CRL, {"network": {"latent_dim": 32, "critic_hidden": [64, 64], "actor_hidden": [64]}}),
    "ddpg_her": (DDPGHER, {"network": {"critic_hidden": [64, 64], "actor_hidden": [64, 64]}}),
    "sac_her": (SACHER, {"network": {"critic_hidden": [64, 64], "actor_hidden": [64, 64]}}),
    "gcbc": (GCBC, {"network": {"actor_hidden": [64, 64]}}),
}
METHODS = sorted(SMALL)
FUTURE_ONLY = {"p_current": 0.0, "p_future": 1.0, "p_random": 0.0}
NAMESPACES = {"critic", "actor", "dynamics", "lagrange", "her", "loss"}
QUIET = {"accelerator": "cpu", "enable_progress_bar": False, "enable_model_summary": False}


def synthetic_batch(n: int = 32, seed: int = 0) -> GoalBatch:
    g = torch.Generator().manual_seed(seed)

    def r(*shape: int) -> torch.Tensor:
        return torch.randn(*shape, generator=g)

    return GoalBatch(
        observations=r(n, 4),
        actions=r(n, 2).clamp(-1, 1),
        next_observations=r(n, 4),
        costs=r(n).abs() + 0.1,
        goals=r(n, 4),
        goal_costs=r(n).abs() * 5,
        goal_in_trajectory=torch.rand(n, generator=g) < 0.6,
        random_goals=r(n, 4),
    )


EXPLICIT_RADIUS = {"her": {"success_threshold": 0.45}}
"""make_spec names no env, so the HER learners get their goal radius spelled out."""


def small_model(method: str, seed: int = 0, **overrides: Any) -> Any:
    cls, kwargs = SMALL[method]
    radius = EXPLICIT_RADIUS if method in ("ddpg_her", "sac_her") else {}
    return cls(spec=make_spec(4, 2, [0, 1]), seed=seed, **{**kwargs, **radius, **overrides})


@pytest.mark.parametrize("method", ["ddpg_her", "sac_her"])
def test_her_goal_radius_is_the_configs_or_the_data_families(method: str) -> None:
    cls, kwargs = SMALL[method]
    assert small_model(method).success_threshold() == 0.45
    spec = {**make_spec(4, 2, [0, 1]), "env_id": "FetchPush-v4"}
    assert cls(spec=spec, **kwargs).success_threshold() == 0.05  # FetchPush's own 5 cm
    with pytest.raises(QPRLError, match="her.success_threshold is not set.*no env family"):
        cls(spec=make_spec(4, 2, [0, 1]), **kwargs).success_threshold()


def plain_step(model: Any, opt: torch.optim.Optimizer, batch: GoalBatch) -> dict[str, float]:
    terms, metrics = model.compute_losses(batch)
    opt.zero_grad(set_to_none=True)
    sum(terms.values()).backward()
    model.apply_update(opt)
    return {k: float(v) for k, v in metrics.items()}


def critic_parameters(model: Any) -> list[torch.nn.Parameter]:
    if isinstance(model, QRL):
        return [p for m in model.critic_modules() for p in m.parameters()]
    return list(model.critic.parameters()) if hasattr(model, "critic") else []


@pytest.fixture(scope="module")
def tiny_dataset(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, str]:
    root = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        ids = build_tiny_pointmaze(steps=2000, seed=0)
    return root, ids[1]


def tiny_dm(tiny_dataset: tuple[Path, str], mp: pytest.MonkeyPatch, method: str) -> GoalDataModule:
    root, dataset_id = tiny_dataset
    mp.setenv("MINARI_DATASETS_PATH", str(root))
    sampling = FUTURE_ONLY if method in ("crl", "gcbc") else {}
    return GoalDataModule(dataset_id, batch_size=64, steps_per_epoch=50, seed=0, **sampling)


# ---------------------------------------------------------------------- shared losses by hand


def test_her_reward_success_and_twin_td_loss_by_hand() -> None:
    next_obs = torch.tensor([[0.0, 0.0, 5.0, 5.0], [1.0, 0.0, 0.0, 0.0], [0.3, 0.3, 0.0, 0.0]])
    goals = torch.tensor([[0.4, 0.0, -9.0, 9.0], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]])
    success = bc.goal_reached(next_obs, goals, torch.tensor([0, 1]), threshold=0.45)
    # Distances over the goal dims only: 0.4, 1.0, 0.424 (velocities do not count).
    assert success.tolist() == [True, False, True]
    reward, m = bc.her_reward(torch.tensor([1.0, 2.0, 0.5]), success, success_bonus=3.0)
    assert reward.tolist() == pytest.approx([2.0, -2.0, 2.5])
    assert m["her/success_frac"].item() == pytest.approx(2 / 3)

    q = torch.tensor([[1.0, 2.0], [0.0, 4.0]])  # two critics, two rows
    loss, m = bc.twin_q_loss(q, torch.tensor([1.0, 1.0]))
    # Critic 1: errors 0, 1 -> 0.5; critic 2: errors -1, 3 -> 5; summed over critics.
    assert loss.item() == pytest.approx(5.5)
    assert m["critic/td_mse"].item() == pytest.approx(11 / 4)
    assert m["critic/ensemble_gap"].item() == pytest.approx(1.5)


def test_trajectory_bound_raises_only_future_goal_targets_by_hand() -> None:
    target = torch.tensor([-10.0, -1.0, -10.0, -10.0])
    goal_costs = torch.tensor([4.0, 4.0, 0.0, 6.0])
    future = torch.tensor([True, True, False, False])
    out, m = bc.trajectory_bounded_target(target, goal_costs, future)
    # Row 0: the logged path reaches the goal at cost 4, so -10 is raised to -4; row 1 is
    # already above its bound; rows 2 and 3 are not future goals and keep their targets.
    assert out.tolist() == [-4.0, -1.0, -10.0, -10.0]
    assert m["critic/trajectory_bound_frac"].item() == pytest.approx(0.25)


def test_ddpg_bc_and_behaviour_cloning_by_hand() -> None:
    q = torch.tensor([-2.0, -4.0])
    a_pi, a_data = torch.tensor([[0.5, 0.0], [0.0, 0.0]]), torch.tensor([[0.0, 0.0], [0.0, 1.0]])
    loss, m = bc.ddpg_bc_actor_loss(q, a_pi, a_data, alpha_bc=0.5, normalize=True)
    # -mean(q) / mean|q| = 3 / 3 = 1; BC = (0.25 + 1) / 2 = 0.625.
    assert loss.item() == pytest.approx(1.0 + 0.5 * 0.625, rel=1e-5)
    loss, _ = bc.ddpg_bc_actor_loss(q, a_pi, a_data, alpha_bc=0.5, normalize=False)
    assert loss.item() == pytest.approx(3.0 + 0.5 * 0.625)
    # per pair: -mean(-2 / 3, -4 / 5) = 11 / 15
    loss, _ = bc.ddpg_bc_actor_loss(q, a_pi, a_data, alpha_bc=0.5, per_sample=True)
    assert loss.item() == pytest.approx(11 / 15 + 0.5 * 0.625, rel=1e-5)
    loss, m = bc.behaviour_cloning_loss(a_pi, a_data, torch.tensor([False, True]))
    assert loss.item() == pytest.approx(1.0) and m["actor/bc_rows"].item() == 0.5


def test_contrastive_losses_by_hand() -> None:
    logits = torch.tensor([[[2.0, 0.0], [1.0, 1.0]]])  # one critic, two rows
    every = torch.tensor([True, True])
    loss, m = contrastive_critic_loss(logits, every, kind="infonce")
    row0 = -2.0 + math.log(math.exp(2.0) + 1.0)
    row1 = math.log(2.0)
    assert loss.item() == pytest.approx((row0 + row1) / 2, rel=1e-5)
    loss, _ = contrastive_critic_loss(logits, torch.tensor([True, False]), kind="infonce")
    assert loss.item() == pytest.approx(row0, rel=1e-5)  # only positive rows count
    loss, m = contrastive_critic_loss(logits, every, kind="binary")

    def sp(x: float) -> float:
        return math.log1p(math.exp(x))

    # Row 0: label 1 on logit 2, label 0 on 0; row 1: label 0 on 1, label 1 on 1.
    expected = ((sp(-2.0) + sp(0.0)) + (sp(1.0) + sp(-1.0))) / 2
    assert loss.item() == pytest.approx(expected, rel=1e-5)
    assert m["critic/accuracy"].item() == pytest.approx(0.5)  # row 1 ties, argmax picks 0


def test_quasimetric_dynamics_loss_and_squashed_gaussian_log_prob() -> None:
    loss, m = quasimetric_dynamics_loss(torch.tensor([1.0, 0.0]), torch.tensor([2.0, 1.0]))
    assert loss.item() == pytest.approx((1 + 0 + 4 + 1) / 2 / 2)
    assert m["dynamics/d_next_to_pred"].item() == pytest.approx(1.5)
    _, m = quasimetric_dynamics_loss(torch.zeros(1), torch.zeros(1), prefix="dyn/qm")
    assert set(m) == {"dyn/qm/loss", "dyn/qm/d_pred_to_next", "dyn/qm/d_next_to_pred"}

    torch.manual_seed(0)
    actor = SquashedGaussianGoalActor([0.0] * 4, [1.0] * 4, [0, 1], 2, [16])
    obs, goal, noise = torch.randn(5, 4), torch.randn(5, 4), torch.randn(5, 2)
    action, log_prob, mode = actor.sample(obs, goal, noise)
    mu, log_std = actor.distribution(obs, goal)
    reference = torch.distributions.TransformedDistribution(
        torch.distributions.Normal(mu, log_std.exp()),
        [torch.distributions.TanhTransform(cache_size=1)],
    )
    assert torch.allclose(log_prob, reference.log_prob(action).sum(-1), atol=1e-4)
    assert torch.allclose(mode, actor(obs, goal))
    assert bool((log_std >= -5.0).all() and (log_std <= 2.0).all())


# ---------------------------------------------------------------------- each method, no data


@pytest.mark.parametrize("method", METHODS)
def test_output_shapes_and_namespaced_metrics(method: str) -> None:
    model = small_model(method)
    batch = synthetic_batch(n=16)
    terms, metrics = model.compute_losses(batch)
    assert terms and all(v.shape == () and torch.isfinite(v) for v in terms.values())
    assert metrics and {k.split("/")[0] for k in metrics} <= NAMESPACES
    assert all(v.shape == () for v in metrics.values())

    obs, goals = np.random.default_rng(0).normal(size=(7, 4)), np.zeros((7, 2))
    actions = model.act(obs, goals)
    assert actions.shape == (7, 2) and actions.dtype == np.float32
    assert np.all(np.abs(actions) <= 1.0)
    assert model.act(obs[0], goals[0]).shape == (2,)
    with pytest.raises(QPRLError, match="expects observations"):
        model.act(obs[:, :3], goals)

    if isinstance(model, (DDPGHER, SACHER)):
        q = model.critic(batch.observations, batch.actions, batch.goals)
        assert q.shape == (2, 16)
    if isinstance(model, CRL):
        phi = model.critic.encode_state_action(batch.observations, batch.actions)
        psi = model.critic.encode_goal(batch.goals)
        assert phi.shape == psi.shape == (2, 16, 32)
        assert model.critic.pair_logits(phi, psi).shape == (2, 16, 16)
    if isinstance(model, QRL):
        d = model.distance(obs, obs)
        assert d.shape == (7,) and np.allclose(d, 0.0, atol=1e-5)  # d(s, s) = 0 by construction
        assert np.all(model.distance(obs, obs[::-1].copy()) >= 0)


@pytest.mark.parametrize("method", METHODS)
def test_one_step_changes_every_trainable_parameter(method: str) -> None:
    model = small_model(method)
    opt = model.configure_optimizers()
    before = {n: p.detach().clone() for n, p in model.named_parameters()}
    buffers = {n: b.clone() for n, b in model.named_buffers()}
    plain_step(model, opt, synthetic_batch())
    trainable = {n for n, p in model.named_parameters() if p.requires_grad}
    unchanged = [n for n, p in model.named_parameters() if torch.equal(p, before[n])]
    assert trainable and unchanged == []  # target networks move too, by Polyak averaging
    assert all(torch.equal(b, buffers[n]) for n, b in model.named_buffers())
    if hasattr(model, "target_critic"):
        assert not any(p.requires_grad for p in model.target_critic.parameters())


@pytest.mark.parametrize("method", [m for m in METHODS if m != "gcbc"])
def test_actor_loss_does_not_train_the_critic(method: str) -> None:
    model = small_model(method)
    terms, _ = model.compute_losses(synthetic_batch())
    terms["actor"].backward()
    assert all(p.grad is None for p in critic_parameters(model))
    assert all(p.grad is not None for p in model.actor.parameters())


@pytest.mark.parametrize("method", METHODS)
def test_same_seed_same_losses_and_another_seed_differs(method: str) -> None:
    def run(seed: int) -> list[dict[str, float]]:
        model = small_model(method, seed=seed)
        opt = model.configure_optimizers()
        return [plain_step(model, opt, synthetic_batch(seed=k)) for k in range(3)]

    assert run(0) == run(0)
    assert run(0) != run(1)


@pytest.mark.parametrize("method", METHODS)
def test_config_mistakes_are_clear_errors(method: str) -> None:
    cls, _ = SMALL[method]
    spec = make_spec(4, 2, [0, 1])
    with pytest.raises(QPRLError, match=r"Unknown .* config key\(s\) \['network.nope'\]"):
        cls(spec=spec, network={"nope": 1})
    with pytest.raises(QPRLError, match="optim.actor_lr"):
        cls(spec=spec, optim={"actor_lr": 0.0})
    with pytest.raises(QPRLError, match="unknown argument"):
        cls.from_datamodule(object(), bogus={})
    with pytest.raises(QPRLError, match="spec=None"):
        cls()


# ---------------------------------------------------------------------- each method, real data


def read_metrics(log_dir: str) -> list[dict[str, str]]:
    with open(Path(log_dir) / "metrics.csv") as f:
        return list(csv.DictReader(f))


@pytest.mark.parametrize("method", METHODS)
def test_a_short_fit_on_a_tiny_dataset_lowers_the_loss(
    method: str, tiny_dataset: tuple[Path, str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    dm = tiny_dm(tiny_dataset, monkeypatch, method)
    cls, kwargs = SMALL[method]
    model = cls.from_datamodule(dm, optim={"critic_lr": 1e-3, "actor_lr": 1e-3}, **kwargs)
    logger = CSVLogger(tmp_path, name="short")
    trainer = L.Trainer(
        max_steps=150, logger=logger, log_every_n_steps=10, enable_checkpointing=False, **QUIET
    )
    trainer.fit(model, dm)
    rows = read_metrics(logger.log_dir)
    first, last = rows[0], rows[-1]

    def fell(key: str) -> None:
        assert float(last[key]) < float(first[key]), (key, first[key], last[key])

    fell("actor/bc_mse")
    if method == "qrl":
        fell("critic/push")
        assert float(last["critic/d_random_mean"]) > 5 * float(first["critic/d_random_mean"])
        assert float(last["lagrange/local"]) > float(first["lagrange/local"])  # ascent
    elif method == "crl":
        fell("critic/contrastive")
        gap = [float(r["critic/logits_pos"]) - float(r["critic/logits_neg"]) for r in (first, last)]
        assert gap[1] > gap[0] + 0.5
    elif method in ("ddpg_her", "sac_her"):
        fell("critic/td_mse")
        fell("critic/q_mean")  # it learns that reaching goals costs something
    if method == "sac_her":
        fell("lagrange/temperature")  # entropy above its target, so alpha falls


@pytest.mark.parametrize("method", METHODS)
def test_checkpoint_round_trip_and_the_evaluator_loads_it(
    method: str, tiny_dataset: tuple[Path, str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from qprl_offline.evaluation.context import load_checkpoint

    dm = tiny_dm(tiny_dataset, monkeypatch, method)
    cls, kwargs = SMALL[method]
    model = cls.from_datamodule(dm, **kwargs)
    ckpt = ModelCheckpoint(dirpath=tmp_path / "ckpt", save_last=True, every_n_train_steps=5)
    trainer = L.Trainer(
        max_steps=10, default_root_dir=tmp_path, callbacks=[ckpt], logger=False, **QUIET
    )
    trainer.fit(model, dm)
    path = tmp_path / "ckpt" / "last.ckpt"
    payload = torch.load(path, map_location="cpu", weights_only=True)
    assert payload["qprl"]["learner"] == method and payload["global_step"] == 10
    assert payload["hyper_parameters"]["spec"]["dataset_id"] == dm.dataset_id

    loaded = cls.load(path)
    obs = dm.train_transitions.observations[:20]
    goals = dm.train_transitions.observations[20:40, :2]
    assert np.array_equal(model.act(obs, goals), loaded.act(obs, goals))
    batch = dm.sample(np.random.default_rng(3))
    model.eval()
    with torch.no_grad():  # same weights and same noise state -> the same losses
        assert {k: float(v) for k, v in model.compute_losses(batch)[1].items()} == {
            k: float(v) for k, v in loaded.compute_losses(batch)[1].items()
        }

    evaluated = load_checkpoint(path)
    assert type(evaluated.model) is cls and evaluated.learner == method
    assert evaluated.dataset_id == dm.dataset_id and evaluated.cost_model is not None
    assert np.array_equal(evaluated.model.act(obs, goals), loaded.act(obs, goals))

    other = "gcbc" if method != "gcbc" else "qrl"
    with pytest.raises(QPRLError, match=f"holds a '{method}' model"):
        SMALL[other][0].load(path)


@pytest.mark.parametrize("method", METHODS)
def test_validation_logs_val_metrics_without_touching_the_training_noise(
    method: str, tiny_dataset: tuple[Path, str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    root, dataset_id = tiny_dataset
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    sampling = FUTURE_ONLY if method in ("crl", "gcbc") else {}
    dm = GoalDataModule(
        dataset_id, batch_size=32, steps_per_epoch=50, val_fraction=0.3, val_batches=2, **sampling
    )
    cls, kwargs = SMALL[method]
    model = cls.from_datamodule(dm, **kwargs)
    state = model.noise_generator.get_state()
    trainer = L.Trainer(max_steps=0, logger=False, num_sanity_val_steps=0, **QUIET)
    metrics = trainer.validate(model, dm, verbose=False)[0]
    assert set(metrics) == {f"val/{k}" for k in cls.val_keys}
    assert all(math.isfinite(v) for v in metrics.values())
    assert torch.equal(model.noise_generator.get_state(), state)


def test_a_resumed_sac_run_continues_exactly(
    tiny_dataset: tuple[Path, str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    # SAC draws noise every step and keeps target networks: both must resume where they were.
    dm = tiny_dm(tiny_dataset, monkeypatch, "sac_her")
    kwargs = SMALL["sac_her"][1]

    def trainer(steps: int, name: str) -> L.Trainer:
        ckpt = ModelCheckpoint(dirpath=tmp_path / name, save_last=True, every_n_train_steps=4)
        return L.Trainer(max_steps=steps, callbacks=[ckpt], logger=False, **QUIET)

    straight = SACHER.from_datamodule(dm, **kwargs)
    trainer(8, "straight").fit(straight, dm)
    first = SACHER.from_datamodule(dm, **kwargs)
    trainer(4, "split").fit(first, dm)
    resumed = SACHER.from_datamodule(dm, **kwargs)
    trainer(8, "split").fit(resumed, dm, ckpt_path=str(tmp_path / "split" / "last.ckpt"))
    a, b = straight.state_dict(), resumed.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)


# ---------------------------------------------------------------------- shipped configs


def shipped(pattern: str) -> list[Path]:
    return sorted((REPO / "trainers").glob(pattern))


def model_args(cfg: dict[str, Any]) -> dict[str, Any]:
    return cfg["model"].get("init_args", cfg["model"])


BASELINE_CONFIGS = [
    p
    for method in ("qrl", "crl", "ddpg-her", "sac-her", "gcbc")
    for p in shipped(f"{method}-pointmaze-*.yaml")
]
ABLATIONS = {
    "no-constraint": ("critic", "constraint", False),
    "metric": ("network", "head", "metric"),
    "linear-phi": ("network", "linear_potential", True),
    "no-lyapunov": ("actor", "lyapunov", False),
}


def test_every_method_has_a_config_per_maze() -> None:
    names = {p.stem for p in BASELINE_CONFIGS}
    assert names == {
        f"{m}-pointmaze-{maze}"
        for m in ("qrl", "crl", "ddpg-her", "sac-her", "gcbc")
        for maze in ("umaze", "medium", "large", "giant")
    }


@pytest.mark.parametrize("path", BASELINE_CONFIGS, ids=lambda p: p.stem)
def test_baseline_configs_build_and_share_the_qprl_budget(path: Path) -> None:
    cfg = yaml.safe_load(path.read_text())
    maze = path.stem.rsplit("-", 1)[-1]
    reference = yaml.safe_load((REPO / "trainers" / f"qprl-pointmaze-{maze}.yaml").read_text())
    assert cfg["trainer"]["max_steps"] == reference["trainer"]["max_steps"]
    assert cfg["data"]["batch_size"] == reference["data"]["batch_size"]
    assert cfg["data"]["dataset_id"] == reference["data"]["dataset_id"]
    assert "Budget" in path.read_text() and "20,000 gradient" in path.read_text()
    width = max(reference["model"].get("init_args", reference["model"])["network"]["actor_hidden"])
    network = cfg["model"]["init_args"]["network"]
    assert all(max(v) == width for k, v in network.items() if k.endswith("_hidden")), network

    module, _, name = cfg["model"]["class_path"].rpartition(".")
    cls = getattr(importlib.import_module(module), name)
    model = cls(spec=make_spec(4, 2, [0, 1]), **cfg["model"]["init_args"])
    assert module.rsplit(".", 1)[-1] == model.learner_name  # what the evaluator looks up


@pytest.mark.parametrize("ablation", sorted(ABLATIONS))
def test_ablation_configs_flip_one_switch_of_the_medium_qprl_config(ablation: str) -> None:
    from qprl_offline.learners.qprl import QPRL

    path = REPO / "trainers" / f"qprl-ablation-{ablation}-pointmaze-medium.yaml"
    cfg = yaml.safe_load(path.read_text())
    reference = yaml.safe_load((REPO / "trainers" / "qprl-pointmaze-medium.yaml").read_text())
    assert cfg["model"]["class_path"] == "qprl_offline.learners.qprl.QPRL"
    section, key, value = ABLATIONS[ablation]
    ours, theirs = model_args(cfg), model_args(reference)
    assert ours[section][key] == value
    assert theirs[section].get(key) != value
    patched = {s: dict(v) for s, v in theirs.items() if isinstance(v, dict)}
    patched[section][key] = value
    assert {s: v for s, v in ours.items() if isinstance(v, dict)} == patched
    assert cfg["data"] == reference["data"] and cfg["trainer"]["max_steps"] == 20_000
    model = QPRL(spec=make_spec(4, 2, [0, 1]), **ours)
    assert getattr(getattr(model.config, section), key) == value


def test_qprl_fit_trains_a_baseline_from_its_shipped_config(
    tiny_dataset: tuple[Path, str], monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from qprl_offline.cli import main as qprl_main

    root, dataset_id = tiny_dataset
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(root))
    monkeypatch.chdir(tmp_path)  # the shipped config writes under runs/ relative to cwd
    cfg = yaml.safe_load((REPO / "trainers" / "qrl-pointmaze-umaze.yaml").read_text())
    cfg["trainer"].update(max_steps=4, log_every_n_steps=2, enable_progress_bar=False)
    cfg["model"]["init_args"].update(SMALL["qrl"][1])
    cfg["data"].update(dataset_id=dataset_id, batch_size=32)
    (tmp_path / "qrl.yaml").write_text(yaml.safe_dump(cfg))
    # Needs `qprl fit` in LightningCLI subclass mode (model: class_path + init_args).
    assert qprl_main(["fit", "--config", "qrl.yaml"]) == 0, "qprl fit rejected a class_path model"
    last = tmp_path / "runs" / "qrl-pointmaze-umaze" / "checkpoints" / "last.ckpt"
    model = QRL.load(last)
    assert model.spec["dataset_id"] == dataset_id and model.config.network.latent_dim == 32
