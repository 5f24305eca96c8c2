"""DDPG+HER offline: twin-Q DDPG on hindsight-relabelled goals with a TD3+BC regulariser.

Goals come from the GoalDataModule's relabelling mixture (current / future / random states);
the reward is the step cost plus a sparse bonus when ``s'`` reaches the goal, and reaching it
ends the episode (``her.HERLearner``). The critic is a twin Q with Polyak targets;
the target action is the target actor's with clipped Gaussian smoothing noise (TD3's target
policy smoothing); the actor maximises ``min_e Q_e(s, pi(s, g), g)`` normalised by its mean
magnitude, plus ``alpha_bc`` * BC (TD3+BC, Fujimoto & Gu 2021).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from torch import nn

from qprl_offline.data.batch import GoalBatch
from qprl_offline.errors import QPRLError
from qprl_offline.learners.base import OptimConfig, soft_update_, target_copy
from qprl_offline.learners.her import HERConfig, HERLearner, HERNetworkConfig
from qprl_offline.learners.losses import Metrics, ddpg_bc_actor_loss
from qprl_offline.models.networks import GoalActor

LEARNER_NAME = "ddpg_her"


@dataclass(frozen=True)
class DDPGActorConfig:
    """The deterministic actor and its target smoothing."""

    alpha_bc: float = 0.1
    """Weight of the behaviour-cloning term |pi(s, g) - a|^2 (TD3+BC's regulariser)."""
    normalize_q: bool = True
    """Divide the Q term by its detached mean magnitude (TD3+BC), so alpha_bc is scale free."""
    target_noise: float = 0.2
    """Std of the Gaussian noise on target actions (TD3 target policy smoothing; 0: off)."""
    target_noise_clip: float = 0.5
    """The smoothing noise is clipped to +-this."""

    def __post_init__(self) -> None:
        if self.target_noise < 0 or self.target_noise_clip < 0:
            raise QPRLError("Invalid DDPG+HER config: actor.target_noise(_clip) must be >= 0.")


@dataclass(frozen=True)
class DDPGHERConfig:
    """Everything that defines a DDPG+HER model."""

    network: HERNetworkConfig = field(default_factory=HERNetworkConfig)
    her: HERConfig = field(default_factory=HERConfig)
    actor: DDPGActorConfig = field(default_factory=DDPGActorConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)


class DDPGHER(HERLearner):
    """DDPG+HER with a TD3+BC regulariser. Build with ``DDPGHER.from_datamodule(dm)``.

    Args:
        network, her, actor, optim: config sections (dataclasses, or dicts with the same keys).
        seed: seed of the weight initialisation and of the target smoothing noise.
        spec: the data's dims and statistics (``base.data_spec(dm)``; ``qprl fit`` links it).
    """

    learner_name = LEARNER_NAME
    display_name = "DDPG+HER"
    config_type = DDPGHERConfig
    progress_keys = {"q": "critic/q_mean", "td": "critic/td_mse", "bc": "actor/bc_mse"}

    def __init__(
        self,
        network: HERNetworkConfig = HERNetworkConfig(),  # noqa: B008 - frozen, safe to share
        her: HERConfig = HERConfig(),  # noqa: B008
        actor: DDPGActorConfig = DDPGActorConfig(),  # noqa: B008
        optim: OptimConfig = OptimConfig(),  # noqa: B008
        seed: int = 0,
        spec: dict[str, Any] | None = None,
    ):
        super().__init__(
            {"network": network, "her": her, "actor": actor, "optim": optim},
            seed=seed,
            spec=spec,
        )
        net, sp = self.config.network, self.spec
        with self.seeded():
            self.build_critic()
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
        self.target_actor = target_copy(self.actor)

    def param_groups(self) -> list[tuple[str, list[nn.Parameter], float]]:
        o = self.config.optim
        return [
            ("critic", list(self.critic.parameters()), o.critic_lr),
            ("actor", list(self.actor.parameters()), o.actor_lr),
        ]

    def next_value(
        self, next_obs: torch.Tensor, goals: torch.Tensor
    ) -> tuple[torch.Tensor, Metrics]:
        a = self.config.actor
        action = self.target_actor(next_obs, goals)
        # A discrete target policy is already a distribution: its value is an expectation.
        if a.target_noise > 0 and not self.action_space.discrete:
            noise = self.standard_normal(*action.shape) * a.target_noise
            action = (action + noise.clamp(-a.target_noise_clip, a.target_noise_clip)).clamp(-1, 1)
        return self.policy_q(self.target_critic, next_obs, action, goals), {}

    def actor_terms(self, batch: GoalBatch) -> tuple[dict[str, torch.Tensor], Metrics]:
        a = self.config.actor
        a_pi = self.actor(batch.observations, batch.policy_goals)
        q = self.min_q(batch.observations, a_pi, batch.policy_goals)
        loss, metrics = ddpg_bc_actor_loss(
            q, a_pi, batch.actions, alpha_bc=a.alpha_bc, normalize=a.normalize_q,
            discrete=self.action_space.discrete,
        )
        return {"actor": loss}, metrics

    def after_update(self) -> None:
        super().after_update()
        soft_update_(self.target_actor, self.actor, self.config.her.tau)

    def act_states(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        return self.actor(obs, goal_state)


LEARNER = DDPGHER
"""The class ``qprl eval`` loads a ``'ddpg_her'`` checkpoint with."""
