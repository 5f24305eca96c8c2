"""QRL: Quasimetric RL (Wang et al., 2023), offline, as the authors' code does it.

The critic is a quasimetric ``d(s, g) = IQE(h(f(s)), h(f(g)))`` (encoder ``f``, projector ``h``,
the IQE head of ``models.quasimetric``), trained by

* a global push that maximises ``d`` between states and random goals through the bounded
  ``softplus(offset - d; beta)`` shaping,
* the local constraint ``E[relu(d(s, s') - c)^2] <= eps^2``, with a softplus-parameterised
  Lagrange multiplier learned by dual ascent (QRL charges each step its cost ``c``),
* a latent dynamics loss ``E[d(T(z, a), z')^2 + d(z', T(z, a))^2] / 2`` (squared quasimetric
  distances in both directions, as QRL writes it),

and a deterministic DDPG+BC actor trained through the dynamics: ``d(T(f(s), pi(s, g)), g)``
(normalised by its mean) plus ``alpha_bc`` * BC. This is QPRL without the Phi/Psi decomposition,
the trajectory-cost term and the Lyapunov layer; the push and constraint are the pure losses
both share (``learners.losses``), so both methods optimise exactly the same objective there.
Distances are in median step costs of the dataset, like QPRL's.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from torch import nn

from qprl_offline.data.batch import GoalBatch
from qprl_offline.errors import QPRLError
from qprl_offline.learners.base import DualMultiplier, OptimConfig, frozen
from qprl_offline.learners.latent import LatentGoalLearner, LatentNetworkConfig
from qprl_offline.learners.losses import (
    LossOut,
    Metrics,
    ddpg_bc_actor_loss,
    global_push_loss,
    local_constraint_loss,
    quasimetric_dynamics_loss,
)

LEARNER_NAME = "qrl"


# ---------------------------------------------------------------------- config


@dataclass(frozen=True)
class QRLNetworkConfig(LatentNetworkConfig):
    """Sizes and kinds of every network (the head is a quasimetric: 'iqe', QRL's, or 'mrn')."""

    def __post_init__(self) -> None:
        if self.head not in ("iqe", "mrn"):
            raise QPRLError(
                f"Invalid QRL config: network.head={self.head!r}; QRL uses a quasimetric head, "
                "'iqe' or 'mrn'."
            )
        if self.head == "iqe" and self.head_dim % self.head_components != 0:
            raise QPRLError(
                f"Invalid QRL config: network.head_dim={self.head_dim} must be divisible by "
                f"network.head_components={self.head_components} for IQE."
            )
        if self.head == "mrn" and self.head_dim % 2 != 0:
            raise QPRLError(f"Invalid QRL config: network.head_dim={self.head_dim} must be even.")


@dataclass(frozen=True)
class QRLCriticConfig:
    """The quasimetric critic. Distances are in median step costs."""

    push_beta: float = 0.01
    """Softplus sharpness of the global push (QRL maze2d: 0.01)."""
    push_offset: float = 500.0
    """Distance beyond which random pairs are no longer pushed apart (QRL maze2d: 500)."""
    epsilon: float = 0.25
    """Allowed RMS excess of d(s, s') over the step cost."""
    multiplier_init: float = 0.01
    """Initial Lagrange multiplier of the local constraint."""
    multiplier_mode: str = "softplus"
    """'softplus' (QRL's: lambda = softplus(raw)), 'projected' or 'log' (see
    ``DualMultiplier``)."""
    multiplier_floor: float = 1e-3
    """The smallest lambda of a 'log' multiplier."""

    def __post_init__(self) -> None:
        if not (self.push_beta > 0 and self.epsilon > 0 and self.multiplier_init > 0):
            raise QPRLError(
                "Invalid QRL config: critic.push_beta, critic.epsilon and critic.multiplier_init "
                "must be > 0."
            )


@dataclass(frozen=True)
class QRLDynamicsConfig:
    """The latent dynamics loss."""

    weight: float = 1.0
    """Weight of the squared bidirectional quasimetric dynamics error (QRL maze2d: 1)."""


@dataclass(frozen=True)
class QRLActorConfig:
    """Deterministic tanh actor trained through the latent dynamics (DDPG+BC)."""

    alpha_bc: float = 0.1
    """Weight of the behaviour-cloning term |pi(s, g) - a|^2."""
    normalize_distance: bool = True
    """Divide the distance term by its detached mean (OGBench's QRL), so alpha_bc is scale free."""
    normalize_per_sample: bool = False
    """With normalize_distance: divide each pair's distance by its own detached |d| + 1
    (``losses.scaled_mean``), so pairs near their goal weigh as much as far ones."""
    act_by: str = "actor"
    """How ``act`` picks an action: 'actor' (the trained policy), or, for discrete actions,
    'model': the action whose predicted successor T(f(s), a) the learned distance puts closest
    to the goal (one step of planning through the latent model; a deterministic actor that
    bumps into a wall stays stuck there, a step that closes d never does)."""


@dataclass(frozen=True)
class QRLConfig:
    """Everything that defines a QRL model, grouped by part."""

    network: QRLNetworkConfig = field(default_factory=QRLNetworkConfig)
    critic: QRLCriticConfig = field(default_factory=QRLCriticConfig)
    dynamics: QRLDynamicsConfig = field(default_factory=QRLDynamicsConfig)
    actor: QRLActorConfig = field(default_factory=QRLActorConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)


# ---------------------------------------------------------------------- the module


class QRL(LatentGoalLearner):
    """Quasimetric RL. Build with ``QRL.from_datamodule(dm)`` or through ``qprl fit``.

    Args:
        network, critic, dynamics, actor, optim: config sections (dataclasses, or dicts with the
            same keys, which is how checkpoints store them).
        seed: seed of the weight initialisation.
        spec: the data's dims and statistics (``base.data_spec(dm)``; ``qprl fit`` links it).
    """

    learner_name = LEARNER_NAME
    display_name = "QRL"
    config_type = QRLConfig
    progress_keys = {
        "d": "critic/d_random_mean",
        "lam": "lagrange/local",
        "dyn": "dynamics/loss",
    }
    val_keys = (
        "critic/loss",
        "critic/d_random_mean",
        "critic/local_sq_dev",
        "dynamics/loss",
        "actor/d",
        "actor/bc_mse",
    )

    def __init__(
        self,
        network: QRLNetworkConfig = QRLNetworkConfig(),  # noqa: B008 - frozen, safe to share
        critic: QRLCriticConfig = QRLCriticConfig(),  # noqa: B008
        dynamics: QRLDynamicsConfig = QRLDynamicsConfig(),  # noqa: B008
        actor: QRLActorConfig = QRLActorConfig(),  # noqa: B008
        optim: OptimConfig = OptimConfig(),  # noqa: B008
        seed: int = 0,
        spec: dict[str, Any] | None = None,
    ):
        super().__init__(
            {
                "network": network,
                "critic": critic,
                "dynamics": dynamics,
                "actor": actor,
                "optim": optim,
            },
            seed=seed,
            spec=spec,
        )
        self.check_act_by()
        net, sp = self.config.network, self.spec
        with self.seeded():
            self.encoder = net.encoder(sp)
            self.transition = net.transition(sp)
            self.quasimetric = net.distance_head()
            self.actor = net.actor(sp)
        c = self.config.critic
        self.local_multiplier = DualMultiplier(c.multiplier_init, c.multiplier_mode,
                                               min_value=c.multiplier_floor)

    # ------------------------------------------------------------------ parts

    def critic_modules(self) -> list[nn.Module]:
        return [self.encoder, self.transition, self.quasimetric]

    def param_groups(self) -> list[tuple[str, list[nn.Parameter], float]]:
        o = self.config.optim
        return [
            ("critic", [p for m in self.critic_modules() for p in m.parameters()], o.critic_lr),
            ("actor", list(self.actor.parameters()), o.actor_lr),
            ("lagrange", list(self.local_multiplier.parameters()), o.multiplier_lr),
        ]

    def after_update(self) -> None:
        self.local_multiplier.project_()

    def goal_code(self, z: torch.Tensor) -> torch.Tensor:
        return self.quasimetric.project(z)

    def code_distance(self, sources: torch.Tensor, codes: torch.Tensor) -> torch.Tensor:
        return self.quasimetric.distance(sources, codes)

    def latent_distance(self, z_s: torch.Tensor, z_g: torch.Tensor) -> torch.Tensor:
        """d in latent space (scaled cost units), broadcasting."""
        return self.quasimetric(z_s, z_g)

    # ------------------------------------------------------------------ losses

    def compute_losses(self, batch: GoalBatch) -> tuple[dict[str, torch.Tensor], Metrics]:
        c, n = self.config.critic, batch.batch_size
        costs = batch.costs * self.cost_scale
        # One encoder and projector pass per distinct batch of states.
        z = self.encoder(
            torch.cat(
                [batch.observations, batch.next_observations, batch.goals, batch.random_goals]
            )
        )
        z_s, z_n, _, _ = z.split(n)
        p_s, p_n, p_g, p_r = self.quasimetric.project(z).split(n)
        z_pred = self.transition(z_s, batch.actions)
        p_pred = self.quasimetric.project(z_pred)
        d = self.quasimetric.distance(
            torch.cat([p_s, p_s, p_pred, p_n]), torch.cat([p_n, p_r, p_n, p_pred])
        )
        d_local, d_random, d_pred_next, d_next_pred = d.split(n)

        terms: dict[str, torch.Tensor] = {}
        metrics: Metrics = {}

        def add(name: str, weight: float, out: LossOut) -> None:
            terms[name] = weight * out[0]
            metrics.update(out[1])

        add(
            "push",
            1.0,
            global_push_loss(d_random, beta=c.push_beta, offset=c.push_offset),
        )
        multiplier = self.local_multiplier.value()
        local = local_constraint_loss(d_local, costs, epsilon=c.epsilon, multiplier=multiplier)
        add("local", 1.0, (local.loss, local.metrics))
        add(
            "dynamics",
            self.config.dynamics.weight,
            quasimetric_dynamics_loss(d_pred_next, d_next_pred),
        )

        # Actor: through the frozen critic and dynamics, from detached latents.
        a = self.config.actor
        p_pg = p_g.detach()
        if batch.actor_goals is not None:  # the actor's own goals: one more encoder pass
            with torch.no_grad():
                p_pg = self.quasimetric.project(self.encoder(batch.actor_goals))
        a_pi = self.actor(batch.observations, batch.policy_goals)
        z_actor = z_s.detach()
        with frozen(*self.critic_modules()):
            d_pi = self.action_space.expected(
                lambda act: self.quasimetric.distance(
                    self.quasimetric.project(self.transition(z_actor, act)), p_pg),
                a_pi,
            )
        add(
            "actor",
            1.0,
            ddpg_bc_actor_loss(
                -d_pi, a_pi, batch.actions, alpha_bc=a.alpha_bc, normalize=a.normalize_distance,
                per_sample=a.normalize_per_sample, discrete=self.action_space.discrete,
            ),
        )
        metrics["actor/d"] = d_pi.detach().mean()

        # Dual ascent (its gradient only reaches the multiplier).
        terms["lagrange"] = self.local_multiplier.ascent_loss(local.violation)
        metrics["lagrange/local"] = multiplier.detach()
        metrics["critic/loss"] = (terms["push"] + terms["local"] + terms["dynamics"]).detach()
        if hasattr(self.quasimetric, "raw_alpha"):
            metrics["critic/alpha_maxmean"] = torch.sigmoid(self.quasimetric.raw_alpha).detach()
        return terms, metrics

    # ------------------------------------------------------------------ acting and diagnostics

    def act_states(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        return self.policy_actions(obs, goal_state)


LEARNER = QRL
"""The class ``qprl eval`` loads a ``'qrl'`` checkpoint with."""
