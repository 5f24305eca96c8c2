"""The constraint-cost critic Q_c(s, a): the discounted chance of entering a hazard soon.

A hazard is a constraint, not a cost to trade against distance, so it gets a value of its own
(Lyapunov-based safe RL builds its Lyapunov function from the constraint-cost value, Chow et
al. 2018): ``Q_c(s, a)`` regresses onto ``e + (1 - e) * gamma_c * V_c(s')``, where ``e`` flags
the transition that entered a hazard and ``V_c(s)`` is a low expectile of ``Q_c(s, a)`` over
the dataset's actions at s, the safest continuation the data supports (in-support targets, as
IQL and FISOR train theirs; no action outside the data is ever queried for a target). It does
not depend on the goal: where the hazards are is a property of the world.

``gamma_c`` sets the look-ahead in steps. PointMaze's ball at its top speed (4.7 m/s, reached
after 20 full-force steps) needs 20 full-brake steps to stop, and at 2.4 m/s 10 steps, so
0.95 (a horizon of 1 / (1 - gamma_c) = 20 steps) sees an entry while braking can still avoid
it; an entry k steps ahead is valued gamma_c^k (0.36 at k = 20).

Two users: ``ConstraintCritic``, a learner of its own (``qprl fit`` with
``trainers/constraint-critic-*.yaml``), whose checkpoint shields any policy at evaluation
(``qprl eval POLICY --shield-critic CKPT``); and QPRL, which trains the same ``ConstraintValue``
beside its critic when its Lyapunov layer watches the constraint cost.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from qprl_offline.data.batch import GoalBatch
from qprl_offline.errors import QPRLError
from qprl_offline.learners.base import GoalLearner, OptimConfig, soft_update_, target_copy
from qprl_offline.learners.losses import Metrics, constraint_value_targets, expectile_loss
from qprl_offline.models.networks import Normalizer, mlp

LEARNER_NAME = "constraint_critic"
_INITIAL_LOGIT = -4.6
"""Output bias at init: Q_c = V_c = 0.01 everywhere. Entries are rare (about 0.1% of logged
steps), so starting at sigmoid(0) = 0.5 would spend thousands of steps bootstrapping the
values down before the critic learns where the hazards are."""


@dataclass(frozen=True)
class ConstraintValueConfig:
    """The constraint-cost critic's networks and targets."""

    hidden: tuple[int, ...] = (256, 256)
    """Hidden widths of the Q_c and V_c MLPs."""
    activation: str = "relu"
    """Activation: relu, gelu or silu."""
    layer_norm: bool = False
    """LayerNorm after each hidden layer."""
    gamma: float = 0.95
    """gamma_c: look-ahead of the entry value (horizon 1 / (1 - gamma) steps; see the module
    docstring for why 20 steps on PointMaze)."""
    expectile: float = 0.1
    """tau of V_c's expectile over the dataset's actions (low: the safest in-support action)."""
    target_tau: float = 0.005
    """Polyak rate of Q_c's target network (what V_c regresses onto)."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.gamma < 1.0:
            raise QPRLError(f"constraint critic gamma must lie in [0, 1), got {self.gamma}.")
        if not 0.0 < self.expectile < 1.0:
            raise QPRLError(
                f"constraint critic expectile must lie in (0, 1), got {self.expectile}.")
        if not 0.0 < self.target_tau <= 1.0:
            raise QPRLError(
                f"constraint critic target_tau must lie in (0, 1], got {self.target_tau}.")


class ConstraintValue(nn.Module):
    """Q_c(s, a) and V_c(s) in [0, 1] (sigmoid outputs), with Q_c's target network."""

    def __init__(self, config: ConstraintValueConfig, obs_mean: Any, obs_std: Any,
                 action_dim: int) -> None:
        super().__init__()
        self.config = config
        self.normalizer = Normalizer(obs_mean, obs_std)
        obs_dim = int(self.normalizer.mean.numel())
        kw = {"activation": config.activation, "layer_norm": config.layer_norm}
        self.q_net = mlp(obs_dim + action_dim, 1, config.hidden, **kw)
        self.v_net = mlp(obs_dim, 1, config.hidden, **kw)
        with torch.no_grad():  # start from "safe almost everywhere", the data's base rate
            for net in (self.q_net, self.v_net):
                net[-1].bias.fill_(_INITIAL_LOGIT)
        self.q_target = target_copy(self.q_net)

    def q_logits(self, obs: torch.Tensor, actions: torch.Tensor, *, target: bool = False
                 ) -> torch.Tensor:
        x = self.normalizer(obs)
        if x.shape[:-1] != actions.shape[:-1]:
            x = x.expand(*actions.shape[:-1], x.shape[-1])
        net = self.q_target if target else self.q_net
        return net(torch.cat([x, actions], -1)).squeeze(-1)

    def q(self, obs: torch.Tensor, actions: torch.Tensor) -> torch.Tensor:
        """Q_c(s, a): the discounted chance that taking a at s leads into a hazard."""
        return torch.sigmoid(self.q_logits(obs, actions))

    @torch.no_grad()
    def q_numpy(self, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Q_c for (N, obs_dim) observations and (N, K, act_dim) or (N, act_dim) actions, on
        the module's own device (what a shield asks of any model that carries one)."""
        device = self.normalizer.mean.device
        obs = torch.as_tensor(np.asarray(observations, dtype=np.float32), device=device)
        act = torch.as_tensor(np.asarray(actions, dtype=np.float32), device=device)
        return self.q(obs.unsqueeze(1) if act.ndim == 3 else obs, act).cpu().numpy()

    def v(self, obs: torch.Tensor) -> torch.Tensor:
        """V_c(s): the same chance under the safest action the data shows at s."""
        return torch.sigmoid(self.v_net(self.normalizer(obs)).squeeze(-1))

    def loss(self, batch: GoalBatch) -> tuple[torch.Tensor, Metrics]:
        """Q_c onto ``e + (1 - e) gamma_c V_c(s')`` (cross-entropy against the soft target) and
        V_c onto Q_c's target at the logged action (low expectile)."""
        if batch.hazard_entries is None:
            raise QPRLError(
                "The constraint-cost critic needs hazard flags, and this dataset's batches "
                "carry none. Train it on a relabelled dataset with hazards (qprl dataset "
                "relabel, or a recipe whose cost config has hazards)."
            )
        cfg = self.config
        entries = batch.hazard_entries
        with torch.no_grad():
            target = constraint_value_targets(entries, self.v(batch.next_observations),
                                              cfg.gamma)
            q_data = torch.sigmoid(self.q_logits(batch.observations, batch.actions,
                                                 target=True))
        logits = self.q_logits(batch.observations, batch.actions)
        q_loss = F.binary_cross_entropy_with_logits(logits, target)
        v = self.v(batch.observations)
        v_loss = expectile_loss(q_data - v, cfg.expectile)
        q = torch.sigmoid(logits.detach())
        e = entries.float()
        metrics: Metrics = {
            "safety/q_loss": q_loss.detach(),
            "safety/v_loss": v_loss.detach(),
            "safety/q_mean": q.mean(),
            "safety/q_entry_mean": (q * e).sum() / e.sum().clamp_min(1.0),
            "safety/v_mean": v.detach().mean(),
            "safety/target_mean": target.mean(),
        }
        return q_loss + v_loss, metrics

    def update_target(self) -> None:
        soft_update_(self.q_target, self.q_net, self.config.target_tau)


# ---------------------------------------------------------------------- the learner


@dataclass(frozen=True)
class ConstraintCriticConfig:
    """Everything that defines a stand-alone constraint-cost critic."""

    critic: ConstraintValueConfig = field(default_factory=ConstraintValueConfig)
    optim: OptimConfig = field(default_factory=OptimConfig)


class ConstraintCritic(GoalLearner):
    """Q_c trained alone on a relabelled dataset, to shield any policy at evaluation.

    It is not a policy: ``qprl eval`` takes its checkpoint as ``--shield-critic`` beside the
    policy's. Build with ``ConstraintCritic.from_datamodule(dm)`` or through ``qprl fit``.

    Args:
        critic, optim: config sections (dataclasses, or dicts with the same keys).
        seed: seed of the weight initialisation.
        spec: the data's dims and statistics (``base.data_spec(dm)``; ``qprl fit`` links it).
    """

    learner_name = LEARNER_NAME
    display_name = "Constraint critic"
    config_type = ConstraintCriticConfig
    progress_keys = {"qc": "safety/q_mean", "qc_entry": "safety/q_entry_mean"}
    val_keys = ("safety/q_loss", "safety/v_loss", "safety/q_entry_mean")

    def __init__(
        self,
        critic: ConstraintValueConfig = ConstraintValueConfig(),  # noqa: B008 - frozen
        optim: OptimConfig = OptimConfig(),  # noqa: B008
        seed: int = 0,
        spec: dict[str, Any] | None = None,
    ):
        super().__init__({"critic": critic, "optim": optim}, seed=seed, spec=spec)
        sp = self.spec
        with self.seeded():
            self.constraint = ConstraintValue(self.config.critic, sp["obs_mean"], sp["obs_std"],
                                              sp["action_dim"])

    def param_groups(self) -> list[tuple[str, list[nn.Parameter], float]]:
        params = [p for p in self.constraint.parameters() if p.requires_grad]
        return [("critic", params, self.config.optim.critic_lr)]

    def compute_losses(self, batch: GoalBatch) -> tuple[dict[str, torch.Tensor], Metrics]:
        loss, metrics = self.constraint.loss(batch)
        return {"constraint": loss}, metrics

    def after_update(self) -> None:
        self.constraint.update_target()

    def act_states(self, obs: torch.Tensor, goal_state: torch.Tensor) -> torch.Tensor:
        raise QPRLError(
            "A constraint-cost critic is not a policy, so it cannot act. Evaluate a policy "
            "checkpoint and pass this one as its shield: qprl eval POLICY.ckpt --shield-critic "
            "THIS.ckpt."
        )

    @torch.no_grad()
    def constraint_values(self, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Q_c for (N, obs_dim) observations and (N, K, act_dim) or (N, act_dim) actions."""
        return self.constraint.q_numpy(observations, actions)


LEARNER = ConstraintCritic
"""The class ``qprl eval`` loads a ``'constraint_critic'`` checkpoint with."""
