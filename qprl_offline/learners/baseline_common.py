"""What the baselines (QRL, CRL, DDPG+HER, SAC+HER, GCBC) share, written once.

* Config plumbing: each baseline's config is a frozen dataclass of frozen section dataclasses;
  ``build_config`` accepts a section as its dataclass, a plain dict (how checkpoints store it)
  or None, and names any unknown key.
* Pure losses that more than one baseline uses: behaviour cloning on logged actions, the
  DDPG+BC actor objective (QRL, CRL, DDPG+HER and SAC+HER all maximise a critic with a BC
  term), the HER goal-reaching reward and the twin-Q TD loss.
* Networks beyond ``models.networks``: an ensemble goal critic ``Q(s, a, g)`` and a tanh-squashed
  Gaussian goal actor (SAC).
* ``GoalLearner``: the LightningModule plumbing every learner needs (spec, seeding, checkpoint
  metadata, ``load``, ``from_datamodule``, the goal-policy ``act``, one-backward manual
  optimisation with named parameter groups and the NaN guard). ``HERLearner`` adds the twin
  critic, its target network and the TD update that DDPG+HER and SAC+HER share.

Every learner takes one backward pass per step: the actor's path through the critic runs with
the critic frozen (so it trains only the actor, against the critic as it was before the step),
and one AdamW with named parameter groups (each with its own learning rate) applies the update,
as QPRL does, which keeps Lightning's ``global_step`` equal to the number of training steps.
"""

from __future__ import annotations

import contextlib
import copy
import dataclasses
import typing
from collections.abc import Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar, TypeVar

import lightning as L
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from qprl_offline.data.batch import GoalBatch
from qprl_offline.errors import QPRLError
from qprl_offline.learners.common import (
    GoalPolicy,
    check_compatible,
    check_finite,
    checkpoint_metadata,
    data_spec,
    load_checkpoint,
    validate_spec,
)
from qprl_offline.models.networks import Normalizer, mlp

Metrics = dict[str, torch.Tensor]
LossOut = tuple[torch.Tensor, Metrics]
_C = TypeVar("_C")
_L = TypeVar("_L", bound="GoalLearner")


# ---------------------------------------------------------------------- configs


@dataclass(frozen=True)
class OptimConfig:
    """Learning rates and update options of a baseline (AdamW, one parameter group per part)."""

    critic_lr: float = 3e-4
    """Learning rate of the critic (encoder, heads, dynamics; unused by GCBC)."""
    actor_lr: float = 3e-4
    """Learning rate of the actor."""
    multiplier_lr: float = 1e-2
    """Learning rate of Lagrange multipliers and of SAC's temperature (ascent)."""
    weight_decay: float = 0.0
    """Decoupled (AdamW) weight decay on network weights."""
    grad_clip_norm: float = 0.0
    """Clip each network group's gradient norm to this (0: no clipping)."""

    def __post_init__(self) -> None:
        for name in ("critic_lr", "actor_lr", "multiplier_lr"):
            if not getattr(self, name) > 0:
                raise QPRLError(f"Invalid config: optim.{name}={getattr(self, name)} must be > 0.")


def config_to_dict(config: Any) -> dict[str, dict[str, Any]]:
    """A nested config as plain dicts (tuples as lists), safe for ``weights_only`` loading."""
    return {
        f.name: {
            k.name: list(v)
            if isinstance(v := getattr(getattr(config, f.name), k.name), tuple)
            else v
            for k in dataclasses.fields(getattr(config, f.name))
        }
        for f in dataclasses.fields(config)
    }


def _section_types(config_type: type) -> dict[str, type]:
    hints = typing.get_type_hints(config_type)
    return {f.name: hints[f.name] for f in dataclasses.fields(config_type)}


def coerce_section(cls: type[_C], value: Any, section: str, learner: str) -> _C:
    """A section given as its dataclass, a dict of its fields, or None (the defaults)."""
    if value is None:
        return cls()
    if isinstance(value, cls):
        return value
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        value = {f.name: getattr(value, f.name) for f in dataclasses.fields(value)}
    if not isinstance(value, Mapping):
        raise QPRLError(f"{learner} config section {section!r} must be a mapping, got {value!r}.")
    fields = {f.name: f for f in dataclasses.fields(cls)}  # type: ignore[arg-type]
    unknown = sorted(set(value) - set(fields))
    if unknown:
        raise QPRLError(
            f"Unknown {learner} config key(s) {[f'{section}.{k}' for k in unknown]}. Valid keys "
            f"of {section!r}: {sorted(fields)}."
        )
    defaults = cls()
    kwargs = {
        k: tuple(v) if isinstance(getattr(defaults, k), tuple) and isinstance(v, list) else v
        for k, v in value.items()
    }
    return cls(**kwargs)


def build_config(config_type: type[_C], sections: Mapping[str, Any], learner: str) -> _C:
    """The top-level config from a mapping of sections, naming unknown sections or keys."""
    types = _section_types(config_type)
    unknown = sorted(set(sections) - set(types))
    if unknown:
        raise QPRLError(
            f"Unknown {learner} config section(s) {unknown}; the sections are {sorted(types)} "
            "(plus seed and spec)."
        )
    return config_type(
        **{
            name: coerce_section(cls, sections.get(name), name, learner)
            for name, cls in types.items()
        }
    )


# ---------------------------------------------------------------------- shared losses


def _stats(prefix: str, x: torch.Tensor) -> Metrics:
    x = x.detach()
    return {f"{prefix}_mean": x.mean(), f"{prefix}_min": x.min(), f"{prefix}_max": x.max()}


def masked_mean(x: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    """Mean of ``x`` over rows where ``mask`` holds (0 when no row does)."""
    if mask is None:
        return x.mean()
    m = mask.to(x.dtype)
    return (x * m).sum() / m.sum().clamp_min(1.0)


def future_goal_mask(batch: GoalBatch) -> torch.Tensor:
    """Rows whose goal lies strictly later in the state's own trajectory (step costs are > 0),
    the positives of hindsight relabelling with future goals (GCBC, CRL)."""
    return batch.goal_in_trajectory & (batch.goal_costs > 0)


def behaviour_cloning_loss(
    actions_pi: torch.Tensor, actions_data: torch.Tensor, mask: torch.Tensor | None = None
) -> LossOut:
    """``E|pi(s, g) - a|^2`` over the rows in ``mask`` (GCBC's loss and every BC regulariser)."""
    sq = (actions_pi - actions_data).square().sum(-1)
    loss = masked_mean(sq, mask)
    metrics: Metrics = {"actor/bc_mse": loss.detach()}
    if mask is not None:
        metrics["actor/bc_rows"] = mask.float().mean().detach()
    return loss, metrics


def ddpg_bc_actor_loss(
    q: torch.Tensor,
    actions_pi: torch.Tensor,
    actions_data: torch.Tensor,
    *,
    alpha_bc: float,
    normalize: bool = True,
) -> LossOut:
    """DDPG+BC: maximise the critic's value of the policy's action, plus ``alpha_bc`` * BC.

    With ``normalize`` the value term is divided by its detached mean magnitude (TD3+BC's
    ``lambda``, as OGBench writes it), so ``alpha_bc`` means the same whatever the value scale.
    ``q`` is a value to maximise (for a distance-based critic, pass ``-d``).
    """
    q_mean = q.mean()
    scale = q.detach().abs().mean() + 1e-6
    q_term = -q_mean / scale if normalize else -q_mean
    bc, bc_metrics = behaviour_cloning_loss(actions_pi, actions_data)
    loss = q_term + alpha_bc * bc
    return loss, {
        "actor/q_mean": q_mean.detach(),
        "actor/q_abs_mean": scale - 1e-6,
        **bc_metrics,
        "actor/loss": loss.detach(),
    }


def goal_reached(
    next_observations: torch.Tensor,
    goals: torch.Tensor,
    goal_dims: torch.Tensor,
    threshold: float,
) -> torch.Tensor:
    """Success where the goal dims of ``s'`` lie within ``threshold`` (Euclidean) of the goal's."""
    diff = next_observations.index_select(-1, goal_dims) - goals.index_select(-1, goal_dims)
    return torch.linalg.vector_norm(diff, dim=-1) <= threshold


def her_reward(costs: torch.Tensor, success: torch.Tensor, *, success_bonus: float) -> LossOut:
    """Relabelled reward ``-cost + success_bonus * success`` (its metrics ride along)."""
    reward = -costs + success_bonus * success.to(costs.dtype)
    return reward, {
        "her/success_frac": success.float().mean().detach(),
        **_stats("her/reward", reward),
    }


def twin_q_loss(q: torch.Tensor, target: torch.Tensor) -> LossOut:
    """``sum_e E(Q_e(s, a, g) - y)^2`` for an ensemble ``q`` (E, B) and a constant target ``y``."""
    td = q - target.detach().unsqueeze(0)
    loss = td.square().mean(-1).sum()
    return loss, {
        "critic/td_mse": td.detach().square().mean(),
        **_stats("critic/q", q[0]),
        **_stats("critic/target", target),
        "critic/ensemble_gap": (q.max(0).values - q.min(0).values).detach().mean(),
    }


# ---------------------------------------------------------------------- networks


class GoalFeatures(nn.Module):
    """``[s_norm, g_norm[goal_dims]]``: the inputs every goal-conditioned MLP takes.

    Goals are lifted goal *states*; only their goal dims carry information (the rest is the
    dataset's template), so only those are fed in.
    """

    def __init__(
        self, obs_mean: Sequence[float], obs_std: Sequence[float], goal_dims: Sequence[int]
    ):
        super().__init__()
        self.normalizer = Normalizer(obs_mean, obs_std)
        self.register_buffer("goal_dims", torch.as_tensor(list(goal_dims), dtype=torch.long))
        self.obs_dim = int(self.normalizer.mean.numel())
        self.out_dim = self.obs_dim + len(goal_dims)

    def goal(self, goal_state: torch.Tensor) -> torch.Tensor:
        return self.normalizer(goal_state).index_select(-1, self.goal_dims)

    def forward(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.normalizer(obs), self.goal(goal_state)], dim=-1)


class GoalCritic(nn.Module):
    """An ensemble of ``Q_e(s, a, g) = MLP_e([s_norm, a, g_norm[goal_dims]])``; returns (E, B)."""

    def __init__(
        self,
        obs_mean: Sequence[float],
        obs_std: Sequence[float],
        goal_dims: Sequence[int],
        action_dim: int,
        hidden: Sequence[int],
        *,
        ensemble: int = 2,
        activation: str = "relu",
        layer_norm: bool = False,
    ):
        super().__init__()
        self.features = GoalFeatures(obs_mean, obs_std, goal_dims)
        self.members = nn.ModuleList(
            mlp(
                self.features.out_dim + action_dim,
                1,
                hidden,
                activation=activation,
                layer_norm=layer_norm,
            )
            for _ in range(ensemble)
        )

    def forward(
        self, obs: torch.Tensor, action: torch.Tensor, goal_state: torch.Tensor
    ) -> torch.Tensor:
        x = torch.cat([self.features(obs, goal_state), action], dim=-1)
        return torch.stack([m(x).squeeze(-1) for m in self.members])


class SquashedGaussianGoalActor(nn.Module):
    """``a = tanh(mu + sigma * eps)`` with ``mu, log sigma = MLP([s_norm, g_norm[goal_dims]])``.

    ``forward`` gives the mode ``tanh(mu)`` (what ``act`` uses); ``sample`` takes the standard
    normal noise as an argument, so sampling stays a pure function of its inputs.
    """

    def __init__(
        self,
        obs_mean: Sequence[float],
        obs_std: Sequence[float],
        goal_dims: Sequence[int],
        action_dim: int,
        hidden: Sequence[int],
        *,
        log_std_min: float = -5.0,
        log_std_max: float = 2.0,
        activation: str = "relu",
        layer_norm: bool = False,
    ):
        super().__init__()
        self.features = GoalFeatures(obs_mean, obs_std, goal_dims)
        self.action_dim = int(action_dim)
        self.log_std_min, self.log_std_max = float(log_std_min), float(log_std_max)
        self.net = mlp(
            self.features.out_dim,
            2 * action_dim,
            hidden,
            activation=activation,
            layer_norm=layer_norm,
        )

    def distribution(
        self, obs: torch.Tensor, goal_state: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor]:
        mu, raw = self.net(self.features(obs, goal_state)).chunk(2, dim=-1)
        # A smooth squash of log sigma into [min, max] keeps the gradient alive at the bounds.
        log_std = self.log_std_min + 0.5 * (self.log_std_max - self.log_std_min) * (
            torch.tanh(raw) + 1.0
        )
        return mu, log_std

    def forward(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        return torch.tanh(self.distribution(obs, goal_state)[0])

    def sample(
        self, obs: torch.Tensor, goal_state: torch.Tensor, noise: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        """(action, log_prob, mode) for standard normal ``noise`` of shape (B, action_dim)."""
        mu, log_std = self.distribution(obs, goal_state)
        u = mu + log_std.exp() * noise
        # log N(u; mu, sigma) - log(1 - tanh(u)^2), the latter as 2 (log 2 - u - softplus(-2u)).
        log_prob = (
            -0.5 * noise.square()
            - log_std
            - 0.5 * np.log(2 * np.pi)
            - 2.0 * (np.log(2.0) - u - F.softplus(-2.0 * u))
        ).sum(-1)
        return torch.tanh(u), log_prob, torch.tanh(mu)


@contextlib.contextmanager
def frozen(*modules: nn.Module) -> Iterator[None]:
    """Run a block with the modules' parameters not requiring grad (gradients pass through)."""
    params = [p for m in modules for p in m.parameters() if p.requires_grad]
    for p in params:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in params:
            p.requires_grad_(True)


@torch.no_grad()
def soft_update_(target: nn.Module, source: nn.Module, tau: float) -> None:
    """Polyak averaging ``target <- (1 - tau) target + tau source`` over parameters."""
    t_params = list(target.parameters())
    s_params = list(source.parameters())
    torch._foreach_lerp_(t_params, s_params, tau)


def target_copy(module: nn.Module) -> nn.Module:
    """A frozen copy of ``module`` to serve as its target network."""
    target = copy.deepcopy(module)
    target.requires_grad_(False)
    return target


# ---------------------------------------------------------------------- the base module


class GoalLearner(L.LightningModule):
    """LightningModule plumbing for a goal-conditioned offline learner.

    A subclass sets ``learner_name`` (= its module name, which the evaluator's loader looks
    up), ``display_name`` and ``config_type``, builds its networks inside ``self.seeded()``,
    and implements ``compute_losses``, ``param_groups`` and ``act_states``. Its ``__init__``
    lists the config sections as typed arguments (LightningCLI reads them from the signature)
    and passes them on here.
    """

    learner_name: ClassVar[str] = ""
    display_name: ClassVar[str] = ""
    config_type: ClassVar[type]
    progress_keys: ClassVar[Mapping[str, str]] = {}
    """Progress-bar label -> metric key."""
    val_keys: ClassVar[tuple[str, ...]] = ()
    """Metrics logged as ``val/<key>`` on validation batches."""
    _NOISE_SALT: ClassVar[int] = 0x5EED

    def __init__(self, sections: Mapping[str, Any], *, seed: int, spec: dict[str, Any] | None):
        super().__init__()
        self.automatic_optimization = False
        self.config = build_config(self.config_type, sections, self.display_name)
        self.spec = validate_spec(spec)
        self.seed = int(seed)
        self.save_hyperparameters(
            {**config_to_dict(self.config), "seed": self.seed, "spec": self.spec}
        )
        sp = self.spec
        self.register_buffer(
            "goal_template", torch.tensor(sp["goal_template"], dtype=torch.float32)
        )
        self.register_buffer("goal_dims", torch.tensor(sp["goal_dims"], dtype=torch.long))
        # Costs are measured in median step costs of the data: scaled cost = cost / step_cost.
        self.cost_scale = 1.0 / float(sp["step_cost"])
        # Sampling noise (SAC's actions, DDPG's target smoothing) comes from this generator, so
        # a seed fixes every loss; its state travels with checkpoints.
        self.noise_generator = torch.Generator().manual_seed(self.seed + self._NOISE_SALT)
        self._policy: GoalPolicy | None = None

    # ------------------------------------------------------------------ construction

    @contextlib.contextmanager
    def seeded(self) -> Iterator[None]:
        """Build networks here: their init depends on ``seed`` only, not on global RNG state."""
        with torch.random.fork_rng(devices=[]):
            torch.manual_seed(self.seed)
            yield

    @classmethod
    def from_datamodule(cls: type[_L], dm: Any, **overrides: Any) -> _L:
        """A model sized for ``dm`` (dims, goal lifting, obs stats); overrides are config
        sections (dataclasses or dicts of fields, e.g. ``actor={"alpha_bc": 0.5}``) or seed."""
        sections = set(_section_types(cls.config_type))
        unknown = sorted(set(overrides) - sections - {"seed"})
        if unknown:
            raise QPRLError(
                f"{cls.display_name}.from_datamodule got unknown argument(s) {unknown}; use "
                f"config sections {sorted(sections)} (as dicts of fields) or seed."
            )
        return cls(spec=data_spec(dm), **overrides)

    @classmethod
    def load(cls: type[_L], path: str | Path, map_location: str | torch.device = "cpu") -> _L:
        """Load a checkpoint written by ``qprl fit`` (``torch.load(weights_only=True)``)."""
        payload = load_checkpoint(path, learner=cls.learner_name)
        model = cls(**payload["hyper_parameters"])
        model.load_state_dict(payload["state_dict"])
        model._restore_noise(payload)
        return model.to(map_location).eval()

    def check_compatible(self, source: Any) -> None:
        """QPRLError naming both sides if ``source`` (data module, goal env, spec) differs."""
        check_compatible(
            self.spec, source, model_name=f"{self.display_name} model ({self.learner_name})"
        )

    # ------------------------------------------------------------------ randomness

    def standard_normal(self, *shape: int) -> torch.Tensor:
        """Standard normal noise from the module's own generator, on the module's device."""
        return torch.randn(shape, generator=self.noise_generator).to(self.device)

    def _restore_noise(self, checkpoint: Mapping[str, Any]) -> None:
        state = checkpoint.get("qprl_noise_state")
        if isinstance(state, torch.Tensor):
            self.noise_generator.set_state(state.to(torch.uint8).cpu())

    # ------------------------------------------------------------------ to implement

    def compute_losses(self, batch: GoalBatch) -> tuple[dict[str, torch.Tensor], Metrics]:
        """All of one step's losses (weighted, to be summed) and metrics. No backward here."""
        raise NotImplementedError

    def param_groups(self) -> list[tuple[str, list[nn.Parameter], float]]:
        """(name, parameters, learning rate) per optimiser group; 'lagrange' is not clipped."""
        raise NotImplementedError

    def act_states(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        """Actions for observations and goal *states* (torch in, torch out)."""
        raise NotImplementedError

    def after_update(self) -> None:
        """Called after every optimiser step (target networks, multiplier projections)."""

    # ------------------------------------------------------------------ optimisation

    def configure_optimizers(self) -> torch.optim.Optimizer:
        o: OptimConfig = self.config.optim  # type: ignore[attr-defined]
        groups, seen = [], set()
        for name, params, lr in self.param_groups():
            seen.update(id(p) for p in params)
            wd = 0.0 if name == "lagrange" else o.weight_decay
            groups.append({"params": params, "lr": lr, "weight_decay": wd, "name": name})
        missing = [n for n, p in self.named_parameters() if p.requires_grad and id(p) not in seen]
        if missing:
            raise RuntimeError(f"{self.display_name}: parameters in no optimiser group: {missing}")
        return torch.optim.AdamW(groups, foreach=True)

    def apply_update(self, optimizer: Any) -> None:
        """After backward: optional per-group clipping, the step, then ``after_update``."""
        clip = self.config.optim.grad_clip_norm  # type: ignore[attr-defined]
        if clip > 0:
            for group in optimizer.param_groups:
                if group.get("name") != "lagrange":
                    torch.nn.utils.clip_grad_norm_(group["params"], clip)
        optimizer.step()
        self.after_update()

    def training_step(self, batch: GoalBatch, batch_idx: int) -> None:
        opt = self.optimizers()
        terms, metrics = self.compute_losses(batch)
        last = None
        if self._trainer is not None and self.trainer.checkpoint_callback is not None:
            last = getattr(self.trainer.checkpoint_callback, "last_model_path", None) or None
        check_finite(terms, self.global_step, last_checkpoint=last)
        total = sum(terms.values())
        opt.zero_grad(set_to_none=True)
        self.manual_backward(total)
        self.apply_update(opt)
        every = self.trainer.log_every_n_steps if self._trainer is not None else 1
        if self.global_step % max(every, 1) == 0 or self.global_step == 1:
            metrics["loss/total"] = total.detach()
            self.log_dict(metrics, on_step=True, on_epoch=False, batch_size=batch.batch_size)
            if self.progress_keys:
                self.log_dict(
                    {label: metrics[key] for label, key in self.progress_keys.items()},
                    prog_bar=True,
                    logger=False,
                    on_step=True,
                    on_epoch=False,
                    batch_size=batch.batch_size,
                )

    def validation_step(self, batch: GoalBatch, batch_idx: int) -> None:
        # Validation must not shift the training noise stream: same seed, same training run.
        state = self.noise_generator.get_state()
        with torch.no_grad():
            _, metrics = self.compute_losses(batch)
        self.noise_generator.set_state(state)
        self.log_dict(
            {f"val/{k}": metrics[k] for k in self.val_keys if k in metrics},
            on_step=False,
            on_epoch=True,
            batch_size=batch.batch_size,
        )

    def transfer_batch_to_device(
        self, batch: Any, device: torch.device, dataloader_idx: int
    ) -> Any:
        # A GoalBatch moves itself (Lightning's generic walk over its fields costs time).
        if isinstance(batch, GoalBatch):
            return batch if batch.device == device else batch.to(device)
        return super().transfer_batch_to_device(batch, device, dataloader_idx)

    # ------------------------------------------------------------------ Lightning hooks

    def setup(self, stage: str) -> None:
        dm = getattr(self._trainer, "datamodule", None) if self._trainer is not None else None
        if dm is not None:
            self.check_compatible(dm)

    def on_save_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        checkpoint["qprl"] = checkpoint_metadata(self.learner_name)
        checkpoint["qprl_noise_state"] = self.noise_generator.get_state()

    def on_load_checkpoint(self, checkpoint: dict[str, Any]) -> None:
        meta = checkpoint.get("qprl")
        if isinstance(meta, Mapping) and meta.get("learner") not in (None, self.learner_name):
            raise QPRLError(
                f"This checkpoint holds a {meta.get('learner')!r} model, not a "
                f"{self.display_name} one; load it with that learner's class."
            )
        # Resuming on other data: say so before the weights fail to fit with a size error.
        saved = checkpoint.get("hyper_parameters", {}).get("spec")
        if isinstance(saved, Mapping):
            try:
                check_compatible(saved, self.spec, model_name="checkpoint")
            except QPRLError as err:
                raise QPRLError(
                    f"{err} (Resuming a run on data other than its own is not possible.)"
                ) from None
        self._restore_noise(checkpoint)

    # ------------------------------------------------------------------ acting

    def lift_goals(self, desired_goal: torch.Tensor) -> torch.Tensor:
        """Goal-space values (N, G) -> goal states (N, obs_dim), as the data module lifts them."""
        out = self.goal_template.expand(*desired_goal.shape[:-1], -1).clone()
        out[..., self.goal_dims] = desired_goal.to(out.dtype)
        return out

    def policy(self) -> GoalPolicy:
        """The goal-policy protocol: numpy ``act(obs, desired_goal) -> actions``."""
        if self._policy is None:
            self._policy = GoalPolicy(
                self.act_states,
                obs_dim=self.spec["obs_dim"],
                action_dim=self.spec["action_dim"],
                goal_dims=self.spec["goal_dims"],
                goal_template=self.spec["goal_template"],
                device=self.device,
                name=self.display_name,
            )
        self._policy.device = self.device
        return self._policy

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """Actions in [-1, 1] for (N, obs_dim) observations and (N, goal_dim) desired goals."""
        return self.policy().act(observation, desired_goal)


# ---------------------------------------------------------------------- HER (DDPG, SAC)


@dataclass(frozen=True)
class HERNetworkConfig:
    """Sizes of the HER learners' networks."""

    critic_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of each Q network."""
    critics: int = 2
    """Q networks in the ensemble; targets and the actor use their minimum (twin Q)."""
    actor_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the actor MLP."""
    activation: str = "relu"
    """Activation of every MLP: relu, gelu or silu."""
    layer_norm: bool = False
    """LayerNorm after each hidden layer."""

    def __post_init__(self) -> None:
        if self.critics < 1:
            raise QPRLError(f"Invalid config: network.critics={self.critics} must be >= 1.")


@dataclass(frozen=True)
class HERConfig:
    """HER relabelling and the TD target. Costs are in median step costs of the dataset."""

    success_threshold: float = 0.45
    """A relabelled goal counts as reached when |goal dims of s' - goal| <= this (PointMaze:
    0.45, FetchPush: 0.05; in the goal's own units)."""
    success_bonus: float = 1.0
    """Sparse reward on reaching the goal; the reward is -cost + success_bonus * success."""
    terminal_on_success: bool = True
    """Do not bootstrap past a transition that reaches its goal."""
    gamma: float = 0.99
    """Discount of the TD target."""
    tau: float = 0.005
    """Polyak rate of the target networks."""

    def __post_init__(self) -> None:
        if not (0.0 <= self.gamma < 1.0):
            raise QPRLError(f"Invalid config: her.gamma={self.gamma} must lie in [0, 1).")
        if not (0.0 < self.tau <= 1.0):
            raise QPRLError(f"Invalid config: her.tau={self.tau} must lie in (0, 1].")
        if not self.success_threshold > 0:
            raise QPRLError(
                f"Invalid config: her.success_threshold={self.success_threshold} must be > 0."
            )


class HERLearner(GoalLearner):
    """The critic side DDPG+HER and SAC+HER share: HER rewards from the batch's relabelled
    goals, a twin Q with a Polyak target, and the TD loss. A subclass gives the target's
    next-state value (``next_value``) and the actor's terms (``actor_terms``)."""

    val_keys = ("critic/td_mse", "critic/q_mean", "her/success_frac", "actor/bc_mse")

    def build_critic(self) -> None:
        """Create ``critic`` and ``target_critic`` (call inside ``seeded()``)."""
        net: HERNetworkConfig = self.config.network  # type: ignore[attr-defined]
        sp = self.spec
        self.critic = GoalCritic(
            sp["obs_mean"],
            sp["obs_std"],
            sp["goal_dims"],
            sp["action_dim"],
            net.critic_hidden,
            ensemble=net.critics,
            activation=net.activation,
            layer_norm=net.layer_norm,
        )
        self.target_critic = target_copy(self.critic)

    def next_value(
        self, next_obs: torch.Tensor, goals: torch.Tensor
    ) -> tuple[torch.Tensor, Metrics]:
        """The bootstrapped value of ``s'`` under the target networks (no grad)."""
        raise NotImplementedError

    def actor_terms(self, batch: GoalBatch) -> tuple[dict[str, torch.Tensor], Metrics]:
        """The actor's (and temperature's) losses, with the critic frozen."""
        raise NotImplementedError

    def compute_losses(self, batch: GoalBatch) -> tuple[dict[str, torch.Tensor], Metrics]:
        h: HERConfig = self.config.her  # type: ignore[attr-defined]
        success = goal_reached(
            batch.next_observations, batch.goals, self.goal_dims, h.success_threshold
        )
        reward, metrics = her_reward(
            batch.costs * self.cost_scale, success, success_bonus=h.success_bonus
        )
        with torch.no_grad():
            next_value, next_metrics = self.next_value(batch.next_observations, batch.goals)
            keep = (~success).to(reward.dtype) if h.terminal_on_success else torch.ones_like(reward)
            target = reward + h.gamma * keep * next_value
        q = self.critic(batch.observations, batch.actions, batch.goals)
        critic_loss, critic_metrics = twin_q_loss(q, target)
        terms = {"critic": critic_loss}
        actor_terms, actor_metrics = self.actor_terms(batch)
        terms.update(actor_terms)
        metrics.update(next_metrics)
        metrics.update(critic_metrics)
        metrics.update(actor_metrics)
        metrics["critic/loss"] = critic_loss.detach()
        return terms, metrics

    def min_q(self, obs: torch.Tensor, actions: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        """``min_e Q_e(s, a, g)`` through the frozen critic (the actor's objective)."""
        with frozen(self.critic):
            return self.critic(obs, actions, goals).min(0).values

    def after_update(self) -> None:
        soft_update_(self.target_critic, self.critic, self.config.her.tau)  # type: ignore[attr-defined]
