"""GCBC: goal-conditioned behaviour cloning, the floor every other method must beat.

``pi(s, g)`` regresses onto the logged action ``a`` where ``g`` is a later state of ``s``'s own
trajectory (hindsight relabelling with future goals, as OGBench's GCBC). Rows whose goal is the
current state or a random state are not used: there the logged action says nothing about how
to reach the goal. The trainer configs therefore draw future goals only (``data.p_future: 1``).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import torch
from torch import nn

from qprl_offline.data.batch import GoalBatch
from qprl_offline.learners.base import GoalLearner, OptimConfig
from qprl_offline.learners.losses import Metrics, behaviour_cloning_loss, future_goal_mask
from qprl_offline.models.networks import GoalActor

LEARNER_NAME = "gcbc"


@dataclass(frozen=True)
class GCBCNetworkConfig:
    """The actor network."""

    actor_hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the actor MLP."""
    activation: str = "relu"
    """Activation: relu, gelu or silu."""
    layer_norm: bool = False
    """LayerNorm after each hidden layer."""


@dataclass(frozen=True)
class GCBCConfig:
    """Everything that defines a GCBC model."""

    network: GCBCNetworkConfig = field(default_factory=GCBCNetworkConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)


class GCBC(GoalLearner):
    """Goal-conditioned behaviour cloning. Build with ``GCBC.from_datamodule(dm)``.

    Args:
        network, optim: config sections (dataclasses, or dicts with the same keys).
        seed: seed of the weight initialisation.
        spec: the data's dims and statistics (``base.data_spec(dm)``; ``qprl fit`` links it).
    """

    learner_name = LEARNER_NAME
    display_name = "GCBC"
    config_type = GCBCConfig
    progress_keys = {"bc": "actor/bc_mse"}
    val_keys = ("actor/bc_mse",)

    def __init__(
        self,
        network: GCBCNetworkConfig = GCBCNetworkConfig(),  # noqa: B008 - frozen, safe to share
        optim: OptimConfig = OptimConfig(),  # noqa: B008
        seed: int = 0,
        spec: dict[str, Any] | None = None,
    ):
        super().__init__({"network": network, "optim": optim}, seed=seed, spec=spec)
        net, sp = self.config.network, self.spec
        with self.seeded():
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
        return [("actor", list(self.actor.parameters()), self.config.optim.actor_lr)]

    def compute_losses(self, batch: GoalBatch) -> tuple[dict[str, torch.Tensor], Metrics]:
        # Actor goals are future goals by construction; the mixture's others are masked out.
        mask = future_goal_mask(batch) if batch.actor_goals is None else None
        a_pi = self.actor(batch.observations, batch.policy_goals)
        loss, metrics = behaviour_cloning_loss(a_pi, batch.actions, mask,
                                               discrete=self.action_space.discrete)
        metrics["actor/loss"] = loss.detach()
        return {"actor": loss}, metrics

    def act_states(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        return self.actor(obs, goal_state)


LEARNER = GCBC
"""The class ``qprl eval`` loads a ``'gcbc'`` checkpoint with."""
