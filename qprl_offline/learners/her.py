"""What DDPG+HER and SAC+HER share: HER rewards from the batch's relabelled goals, a twin Q
with a Polyak target, and the TD update."""

from __future__ import annotations

from dataclasses import dataclass

import torch

from qprl_offline.data.batch import GoalBatch
from qprl_offline.errors import QPRLError
from qprl_offline.families.registry import family_for_env
from qprl_offline.learners.base import GoalLearner, frozen, soft_update_, target_copy
from qprl_offline.learners.losses import (
    Metrics,
    future_goal_mask,
    goal_reached,
    her_reward,
    trajectory_bounded_target,
    twin_q_loss,
)
from qprl_offline.models.networks import GoalCritic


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

    success_threshold: float | None = None
    """A relabelled goal counts as reached when |goal dims of s' - goal| <= this, in the
    goal's own units; None takes the goal radius of the data's env family (its env's own
    success test)."""
    success_bonus: float = 1.0
    """Sparse reward on reaching the goal; the reward is -cost + success_bonus * success."""
    terminal_on_success: bool = True
    """Do not bootstrap past a transition that reaches its goal."""
    gamma: float = 0.99
    """Discount of the TD target."""
    tau: float = 0.005
    """Polyak rate of the target networks."""
    trajectory_bound: bool = False
    """Raise TD targets to minus the observed trajectory cost on future-in-trajectory goals
    (a lower bound on the value: ``losses.trajectory_bounded_target``)."""

    def __post_init__(self) -> None:
        if not (0.0 <= self.gamma < 1.0):
            raise QPRLError(f"Invalid config: her.gamma={self.gamma} must lie in [0, 1).")
        if not (0.0 < self.tau <= 1.0):
            raise QPRLError(f"Invalid config: her.tau={self.tau} must lie in (0, 1].")
        if self.success_threshold is not None and not self.success_threshold > 0:
            raise QPRLError(
                f"Invalid config: her.success_threshold={self.success_threshold} must be > 0."
            )


class HERLearner(GoalLearner):
    """The critic side DDPG+HER and SAC+HER share: HER rewards from the batch's relabelled
    goals, a twin Q with a Polyak target, and the TD loss. A subclass gives the target's
    next-state value (``next_value``) and the actor's terms (``actor_terms``)."""

    val_keys = ("critic/td_mse", "critic/q_mean", "her/success_frac", "actor/bc_mse")

    def success_threshold(self) -> float:
        """The relabelled goal's radius: the config's, else the data's env family's."""
        own = self.config.her.success_threshold  # type: ignore[attr-defined]
        if own is not None:
            return float(own)
        family = family_for_env(self.spec.get("env_id"))
        if family is None or family.goal_radius is None:
            raise QPRLError(
                f"{self.display_name}: her.success_threshold is not set and the data's env "
                f"({self.spec.get('env_id')!r}) belongs to no env family with a goal radius; "
                "set her.success_threshold to the distance at which a goal counts as reached."
            )
        return float(family.goal_radius)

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
            batch.next_observations, batch.goals, self.goal_dims, self.success_threshold()
        )
        reward, metrics = her_reward(
            batch.costs * self.cost_scale, success, success_bonus=h.success_bonus
        )
        with torch.no_grad():
            next_value, next_metrics = self.next_value(batch.next_observations, batch.goals)
            keep = (~success).to(reward.dtype) if h.terminal_on_success else torch.ones_like(reward)
            target = reward + h.gamma * keep * next_value
            if h.trajectory_bound:
                target, bound_metrics = trajectory_bounded_target(
                    target, batch.goal_costs * self.cost_scale, future_goal_mask(batch))
                metrics.update(bound_metrics)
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

    def policy_q(self, critic: torch.nn.Module, obs: torch.Tensor, actions: torch.Tensor,
                 goals: torch.Tensor) -> torch.Tensor:
        """``min_e Q_e(s, a, g)`` of ``critic`` at a policy's actions (in expectation over a
        discrete policy's distribution, ``ActionSpace.expected``)."""
        return self.action_space.expected(
            lambda a: critic(obs, a, goals).min(0).values, actions)

    def min_q(self, obs: torch.Tensor, actions: torch.Tensor, goals: torch.Tensor) -> torch.Tensor:
        """``min_e Q_e(s, a, g)`` through the frozen critic (the actor's objective)."""
        with frozen(self.critic):
            return self.policy_q(self.critic, obs, actions, goals)

    def after_update(self) -> None:
        soft_update_(self.target_critic, self.critic, self.config.her.tau)  # type: ignore[attr-defined]
