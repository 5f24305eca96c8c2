"""Contrastive RL (Eysenbach et al., 2022), offline with a BC term (OGBench's CRL+DDPG+BC).

The critic is an ensemble of bilinear scores ``f_e(s, a, g) = phi_e(s, a) . psi_e(g) / sqrt(D)``
trained contrastively: for each ``(s, a)`` its own future goal (a later state of its trajectory)
is the positive and the batch's other goals are negatives. The score then estimates the log
density ratio of reaching ``g`` from ``(s, a)`` under the data's discounted future-state
distribution, which is a goal-conditioned Q function up to a per-goal constant. The actor
maximises ``min_e f_e(s, pi(s, g), g)`` (normalised, as DDPG+BC) with a BC term.

``loss='infonce'`` is the categorical (InfoNCE) form: each row picks its positive among all the
batch's goals; ``'binary'`` is the binary NCE of the CRL paper and OGBench (the diagonal is 1,
everything else 0). Only rows whose goal is a strict future state are positives; the trainer
configs draw future goals only (``data.p_future: 1``) so no row is wasted.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from qprl_offline.data.batch import GoalBatch
from qprl_offline.errors import QPRLError
from qprl_offline.learners.base import GoalLearner, OptimConfig, frozen
from qprl_offline.learners.losses import (
    LossOut,
    Metrics,
    ddpg_bc_actor_loss,
    future_goal_mask,
    masked_mean,
)
from qprl_offline.models.networks import GoalActor, GoalFeatures, mlp

LEARNER_NAME = "crl"
CONTRASTIVE_LOSSES = ("infonce", "binary")


# ---------------------------------------------------------------------- config


@dataclass(frozen=True)
class CRLNetworkConfig:
    """Sizes of the critic's encoders and the actor."""

    latent_dim: int = 128
    """Width D of the representations phi(s, a) and psi(g)."""
    critic_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of phi and of psi."""
    critics: int = 2
    """Critics in the ensemble (OGBench: 2); the actor maximises their minimum."""
    actor_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the actor MLP."""
    activation: str = "relu"
    """Activation of every MLP: relu, gelu or silu."""
    layer_norm: bool = False
    """LayerNorm after each hidden layer."""

    def __post_init__(self) -> None:
        if self.critics < 1 or self.latent_dim < 1:
            raise QPRLError("Invalid CRL config: network.critics and latent_dim must be >= 1.")


@dataclass(frozen=True)
class CRLCriticConfig:
    """The contrastive critic."""

    loss: str = "infonce"
    """'infonce' (categorical, each (s, a) picks its future goal) or 'binary' (binary NCE)."""

    def __post_init__(self) -> None:
        if self.loss not in CONTRASTIVE_LOSSES:
            raise QPRLError(
                f"Invalid CRL config: critic.loss={self.loss!r}; use one of {CONTRASTIVE_LOSSES}."
            )


@dataclass(frozen=True)
class CRLActorConfig:
    """Deterministic tanh actor, DDPG+BC on the contrastive critic."""

    alpha_bc: float = 0.1
    """Weight of the behaviour-cloning term |pi(s, g) - a|^2."""
    normalize_q: bool = True
    """Divide the critic term by its detached mean magnitude (scale-free alpha_bc)."""


@dataclass(frozen=True)
class CRLConfig:
    """Everything that defines a CRL model."""

    network: CRLNetworkConfig = field(default_factory=CRLNetworkConfig)
    critic: CRLCriticConfig = field(default_factory=CRLCriticConfig)
    actor: CRLActorConfig = field(default_factory=CRLActorConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)


# ---------------------------------------------------------------------- network and loss


class ContrastiveCritic(nn.Module):
    """An ensemble of ``phi_e(s, a)`` and ``psi_e(g)`` encoders; scores are their dot products."""

    def __init__(
        self,
        obs_mean: Sequence[float],
        obs_std: Sequence[float],
        goal_dims: Sequence[int],
        action_dim: int,
        spec: CRLNetworkConfig,
    ):
        super().__init__()
        kw = {"activation": spec.activation, "layer_norm": spec.layer_norm}
        self.features = GoalFeatures(obs_mean, obs_std, goal_dims)
        obs_dim, goal_dim = self.features.obs_dim, len(goal_dims)
        self.phi = nn.ModuleList(
            mlp(obs_dim + action_dim, spec.latent_dim, spec.critic_hidden, **kw)
            for _ in range(spec.critics)
        )
        self.psi = nn.ModuleList(
            mlp(goal_dim, spec.latent_dim, spec.critic_hidden, **kw) for _ in range(spec.critics)
        )
        self.scale = 1.0 / math.sqrt(spec.latent_dim)

    def encode_state_action(self, obs: torch.Tensor, action: torch.Tensor) -> torch.Tensor:
        x = torch.cat([self.features.normalizer(obs), action], dim=-1)
        return torch.stack([f(x) for f in self.phi])  # (E, B, D)

    def encode_goal(self, goal_state: torch.Tensor) -> torch.Tensor:
        g = self.features.goal(goal_state)
        return torch.stack([f(g) for f in self.psi])  # (E, B, D)

    def pair_logits(self, phi: torch.Tensor, psi: torch.Tensor) -> torch.Tensor:
        """(E, B, B): the score of row i's (s, a) with column j's goal."""
        return torch.einsum("eik,ejk->eij", phi, psi) * self.scale

    def diagonal(self, phi: torch.Tensor, psi: torch.Tensor) -> torch.Tensor:
        """(E, B): the score of each row's (s, a) with its own goal."""
        return (phi * psi).sum(-1) * self.scale


def contrastive_critic_loss(
    logits: torch.Tensor, positive: torch.Tensor, *, kind: str = "infonce"
) -> LossOut:
    """The contrastive loss on an ensemble of (E, B, B) logits; row i's positive is column i.

    Only rows in ``positive`` count (their goal is a true future of their (s, a)); every column
    serves as a negative. ``infonce``: cross-entropy of row i over its B columns. ``binary``:
    sigmoid cross-entropy with label 1 on the diagonal and 0 elsewhere.
    """
    if kind not in CONTRASTIVE_LOSSES:
        raise ValueError(f"unknown contrastive loss {kind!r}; use one of {CONTRASTIVE_LOSSES}")
    e, b, _ = logits.shape
    eye = torch.eye(b, device=logits.device, dtype=logits.dtype)
    if kind == "infonce":
        target = torch.arange(b, device=logits.device).expand(e, b)
        per_row = F.cross_entropy(logits.transpose(1, 2), target, reduction="none")  # (E, B)
    else:
        per_row = F.binary_cross_entropy_with_logits(
            logits, eye.expand_as(logits), reduction="none"
        ).sum(-1)
    loss = masked_mean(per_row.mean(0), positive)
    with torch.no_grad():
        mean_logits = logits.mean(0)
        pos = mean_logits.diagonal()
        correct = mean_logits.argmax(-1) == torch.arange(b, device=logits.device)
        negatives = (mean_logits * (1 - eye)).sum() / max(b * (b - 1), 1)
    return loss, {
        "critic/contrastive": loss.detach(),
        "critic/accuracy": masked_mean(correct.float(), positive),
        "critic/logits_pos": masked_mean(pos, positive),
        "critic/logits_neg": negatives,
        "critic/positive_rows": positive.float().mean(),
    }


# ---------------------------------------------------------------------- the module


class CRL(GoalLearner):
    """Contrastive RL with DDPG+BC. Build with ``CRL.from_datamodule(dm)``.

    Args:
        network, critic, actor, optim: config sections (dataclasses, or dicts with the same keys).
        seed: seed of the weight initialisation.
        spec: the data's dims and statistics (``base.data_spec(dm)``; ``qprl fit`` links it).
    """

    learner_name = LEARNER_NAME
    display_name = "CRL"
    config_type = CRLConfig
    progress_keys = {"nce": "critic/contrastive", "acc": "critic/accuracy"}
    val_keys = ("critic/contrastive", "critic/accuracy", "actor/q_mean", "actor/bc_mse")

    def __init__(
        self,
        network: CRLNetworkConfig = CRLNetworkConfig(),  # noqa: B008 - frozen, safe to share
        critic: CRLCriticConfig = CRLCriticConfig(),  # noqa: B008
        actor: CRLActorConfig = CRLActorConfig(),  # noqa: B008
        optim: OptimConfig = OptimConfig(),  # noqa: B008
        seed: int = 0,
        spec: dict[str, Any] | None = None,
    ):
        super().__init__(
            {"network": network, "critic": critic, "actor": actor, "optim": optim},
            seed=seed,
            spec=spec,
        )
        net, sp = self.config.network, self.spec
        with self.seeded():
            self.critic = ContrastiveCritic(
                sp["obs_mean"], sp["obs_std"], sp["goal_dims"], sp["action_dim"], net
            )
            self.actor = GoalActor(
                sp["obs_mean"],
                sp["obs_std"],
                sp["goal_dims"],
                sp["action_dim"],
                net.actor_hidden,
                activation=net.activation,
                layer_norm=net.layer_norm,
                discrete=self.action_space.discrete,
            )

    def param_groups(self) -> list[tuple[str, list[nn.Parameter], float]]:
        o = self.config.optim
        return [
            ("critic", list(self.critic.parameters()), o.critic_lr),
            ("actor", list(self.actor.parameters()), o.actor_lr),
        ]

    def compute_losses(self, batch: GoalBatch) -> tuple[dict[str, torch.Tensor], Metrics]:
        phi = self.critic.encode_state_action(batch.observations, batch.actions)
        psi = self.critic.encode_goal(batch.goals)
        critic_loss, metrics = contrastive_critic_loss(
            self.critic.pair_logits(phi, psi),
            future_goal_mask(batch),
            kind=self.config.critic.loss,
        )
        a = self.config.actor
        psi_pg = psi.detach()
        if batch.actor_goals is not None:  # the actor's own goals
            with torch.no_grad():
                psi_pg = self.critic.encode_goal(batch.actor_goals)
        a_pi = self.actor(batch.observations, batch.policy_goals)
        with frozen(self.critic):
            q = self.action_space.expected(
                lambda act: self.critic.diagonal(
                    self.critic.encode_state_action(batch.observations, act), psi_pg
                ).min(0).values,
                a_pi,
            )
        actor_loss, actor_metrics = ddpg_bc_actor_loss(
            q, a_pi, batch.actions, alpha_bc=a.alpha_bc, normalize=a.normalize_q,
            discrete=self.action_space.discrete,
        )
        metrics.update(actor_metrics)
        metrics["critic/loss"] = critic_loss.detach()
        return {"critic": critic_loss, "actor": actor_loss}, metrics

    def act_states(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        return self.actor(obs, goal_state)


LEARNER = CRL
"""The class ``qprl eval`` loads a ``'crl'`` checkpoint with."""
