"""SAC+HER offline: soft actor-critic on hindsight-relabelled goals with a TD3+BC regulariser.

The critic side (HER rewards, twin Q, Polyak targets, TD loss) is ``her.HERLearner``,
shared with DDPG+HER. The actor is a tanh-squashed Gaussian; the target bootstraps the soft
value ``min_e Q'_e(s', a') - alpha * log pi(a' | s', g)`` with ``a' ~ pi``; the actor maximises
the soft value of its sample, normalised by its mean magnitude, plus ``alpha_bc`` * BC on its
mode. The temperature ``alpha`` is learned by dual ascent on the entropy constraint
``E[-log pi] >= target_entropy`` (Haarnoja et al., 2018b). ``act`` returns the mode.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import torch
from torch import nn

from qprl_offline.data.batch import GoalBatch
from qprl_offline.errors import QPRLError
from qprl_offline.learners.base import DualMultiplier, OptimConfig
from qprl_offline.learners.her import HERConfig, HERLearner, HERNetworkConfig
from qprl_offline.learners.losses import Metrics, behaviour_cloning_loss, ddpg_bc_actor_loss
from qprl_offline.models.networks import CategoricalGoalActor, SquashedGaussianGoalActor

DISCRETE_ENTROPY_FRACTION = 0.5
"""Default target entropy of a discrete actor, as a fraction of the uniform policy's log(n):
half-way, so the temperature neither forces a near-uniform policy onto logged data nor lets
it collapse (the 0.98 of online discrete SAC is tuned for exploration, which offline has not)."""

LEARNER_NAME = "sac_her"


@dataclass(frozen=True)
class SACActorConfig:
    """The squashed Gaussian actor and its entropy temperature."""

    alpha_bc: float = 0.1
    """Weight of the behaviour-cloning term |mode(pi(s, g)) - a|^2 (TD3+BC's regulariser)."""
    normalize_q: bool = True
    """Divide the soft-value term by its detached mean magnitude, so alpha_bc is scale free."""
    temperature_init: float = 0.1
    """Initial entropy temperature alpha (alpha = softplus(raw) > 0)."""
    temperature_lr: float = 3e-4
    """Adam learning rate of the temperature."""
    target_entropy: float | None = None
    """Entropy the temperature steers towards; None: -action_dim (SAC's default)."""
    log_std_min: float = -5.0
    """Lower bound of the actor's log standard deviation."""
    log_std_max: float = 2.0
    """Upper bound of the actor's log standard deviation."""

    def __post_init__(self) -> None:
        if not (self.temperature_init > 0 and self.temperature_lr > 0):
            raise QPRLError(
                "Invalid SAC+HER config: actor.temperature_init and actor.temperature_lr must be "
                "> 0."
            )
        if not self.log_std_min < self.log_std_max:
            raise QPRLError("Invalid SAC+HER config: actor.log_std_min must be < log_std_max.")


@dataclass(frozen=True)
class SACHERConfig:
    """Everything that defines a SAC+HER model."""

    network: HERNetworkConfig = field(default_factory=HERNetworkConfig)
    her: HERConfig = field(default_factory=HERConfig)
    actor: SACActorConfig = field(default_factory=SACActorConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)


class SACHER(HERLearner):
    """SAC+HER with a TD3+BC regulariser. Build with ``SACHER.from_datamodule(dm)``.

    Args:
        network, her, actor, optim: config sections (dataclasses, or dicts with the same keys).
        seed: seed of the weight initialisation and of the actor's sampling noise.
        spec: the data's dims and statistics (``base.data_spec(dm)``; ``qprl fit`` links it).
    """

    learner_name = LEARNER_NAME
    display_name = "SAC+HER"
    config_type = SACHERConfig
    progress_keys = {"q": "critic/q_mean", "td": "critic/td_mse", "alpha": "lagrange/temperature"}

    def __init__(
        self,
        network: HERNetworkConfig = HERNetworkConfig(),  # noqa: B008 - frozen, safe to share
        her: HERConfig = HERConfig(),  # noqa: B008
        actor: SACActorConfig = SACActorConfig(),  # noqa: B008
        optim: OptimConfig = OptimConfig(),  # noqa: B008
        seed: int = 0,
        spec: dict[str, Any] | None = None,
    ):
        super().__init__(
            {"network": network, "her": her, "actor": actor, "optim": optim},
            seed=seed,
            spec=spec,
        )
        net, a, sp = self.config.network, self.config.actor, self.spec
        discrete = self.action_space.discrete
        with self.seeded():
            self.build_critic()
            widths = (sp["obs_mean"], sp["obs_std"], sp["goal_dims"], sp["action_dim"],
                      net.actor_hidden)
            mlp_kw = {"activation": net.activation, "layer_norm": net.layer_norm}
            self.actor: CategoricalGoalActor | SquashedGaussianGoalActor = (
                CategoricalGoalActor(*widths, **mlp_kw) if discrete else
                SquashedGaussianGoalActor(*widths, log_std_min=a.log_std_min,
                                          log_std_max=a.log_std_max, **mlp_kw))
        self.temperature = DualMultiplier(a.temperature_init, "softplus")
        default_entropy = (DISCRETE_ENTROPY_FRACTION * math.log(sp["action_dim"]) if discrete
                           else -float(sp["action_dim"]))
        self.target_entropy = (
            default_entropy if a.target_entropy is None else float(a.target_entropy))

    def param_groups(self) -> list[tuple[str, list[nn.Parameter], float]]:
        o = self.config.optim
        return [
            ("critic", list(self.critic.parameters()), o.critic_lr),
            ("actor", list(self.actor.parameters()), o.actor_lr),
            ("lagrange", list(self.temperature.parameters()), self.config.actor.temperature_lr),
        ]

    def _sample(
        self, obs: torch.Tensor, goals: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
        noise = self.standard_normal(obs.shape[0], self.spec["action_dim"])
        return self.actor.sample(obs, goals, noise)

    def next_value(
        self, next_obs: torch.Tensor, goals: torch.Tensor
    ) -> tuple[torch.Tensor, Metrics]:
        action, log_prob, _ = self._sample(next_obs, goals)
        alpha = self.temperature.value()
        value = self.policy_q(self.target_critic, next_obs, action, goals) - alpha * log_prob
        return value, {"critic/next_entropy": -log_prob.mean()}

    def actor_terms(self, batch: GoalBatch) -> tuple[dict[str, torch.Tensor], Metrics]:
        a = self.config.actor
        action, log_prob, mode = self._sample(batch.observations, batch.policy_goals)
        alpha = self.temperature.value()
        soft_q = (self.min_q(batch.observations, action, batch.policy_goals)
                  - alpha.detach() * log_prob)
        loss, metrics = ddpg_bc_actor_loss(
            soft_q, mode, batch.actions, alpha_bc=a.alpha_bc, normalize=a.normalize_q,
            discrete=self.action_space.discrete,
        )
        # The sample's own distance to the data action is logged, not trained (the mode is).
        metrics["actor/sample_bc_mse"] = behaviour_cloning_loss(
            action, batch.actions, discrete=self.action_space.discrete)[0].detach()
        entropy = -log_prob.mean()
        # alpha rises while the entropy is below its target (violation > 0), falls above it.
        violation = self.target_entropy - entropy
        metrics.update(
            {
                "actor/entropy": entropy.detach(),
                "lagrange/temperature": alpha.detach(),
                "lagrange/entropy_violation": violation.detach(),
            }
        )
        return {"actor": loss, "lagrange": self.temperature.ascent_loss(violation)}, metrics

    def act_states(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        return self.actor(obs, goal_state)


LEARNER = SACHER
"""The class ``qprl eval`` loads a ``'sac_her'`` checkpoint with."""
