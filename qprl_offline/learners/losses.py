"""Pure loss terms more than one learner uses, each ``(loss, metrics)``.

Behaviour cloning on logged actions, the DDPG+BC actor objective (QRL, CRL, DDPG+HER and
SAC+HER all maximise a critic with a BC term), the HER goal-reaching reward, the twin-Q TD
loss, and the quasimetric critic's global push and local constraint (QRL and QPRL optimise
exactly the same objective there). A constrained term also returns its violation, the value
its dual multiplier ascends on. QPRL's own terms are in ``qprl_losses``.
"""

from __future__ import annotations

from typing import NamedTuple

import torch
import torch.nn.functional as F

from qprl_offline.data.batch import GoalBatch

Metrics = dict[str, torch.Tensor]
LossOut = tuple[torch.Tensor, Metrics]


class ConstrainedLoss(NamedTuple):
    """A penalty term of a constraint: the weighted loss, the (detached) violation that the
    constraint's multiplier ascends on (> 0 while broken), and the metrics."""

    loss: torch.Tensor
    violation: torch.Tensor
    metrics: Metrics


def stats(prefix: str, x: torch.Tensor) -> Metrics:
    """Mean, min and max of ``x`` (detached) as ``<prefix>_mean`` / ``_min`` / ``_max``."""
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


def bc_error(
    actions_pi: torch.Tensor, actions_data: torch.Tensor, *, discrete: bool = False
) -> torch.Tensor:
    """Per-row behaviour-cloning error: ``|pi(s, g) - a|^2`` for box actions, or the
    cross-entropy ``-log pi(a | s, g)`` of the logged one-hot action under the actor's
    distribution for discrete ones (probabilities floored at 1e-30, so a logit gap under ~69
    keeps its gradient)."""
    if discrete:
        return -(actions_data * actions_pi.clamp_min(1e-30).log()).sum(-1)
    return (actions_pi - actions_data).square().sum(-1)


def behaviour_cloning_loss(
    actions_pi: torch.Tensor,
    actions_data: torch.Tensor,
    mask: torch.Tensor | None = None,
    *,
    discrete: bool = False,
) -> LossOut:
    """``E[bc_error]`` over the rows in ``mask`` (GCBC's loss and every BC regulariser); the
    metric ``actor/bc_mse`` is that mean (the cross-entropy for discrete actions)."""
    loss = masked_mean(bc_error(actions_pi, actions_data, discrete=discrete), mask)
    metrics: Metrics = {"actor/bc_mse": loss.detach()}
    if mask is not None:
        metrics["actor/bc_rows"] = mask.float().mean().detach()
    return loss, metrics


def scaled_mean(x: torch.Tensor, *, normalize: bool, per_sample: bool = False) -> torch.Tensor:
    """The mean of ``x`` (a value or distance the actor moves), scale-free when ``normalize``.

    The batch form divides by the detached mean ``|x|`` (TD3+BC's ``lambda``, as OGBench writes
    it). ``per_sample`` divides each entry by its own detached ``|x| + 1`` instead, so a pair
    one step from its goal pulls the actor as hard as one across the maze: under the batch
    form, near goals on a large maze get a hundredth of the gradient and behaviour cloning
    alone decides the last steps.
    """
    if not normalize:
        return x.mean()
    if per_sample:
        return (x / (x.detach().abs() + 1.0)).mean()
    return x.mean() / (x.detach().abs().mean() + 1e-6)


def ddpg_bc_actor_loss(
    q: torch.Tensor,
    actions_pi: torch.Tensor,
    actions_data: torch.Tensor,
    *,
    alpha_bc: float,
    normalize: bool = True,
    per_sample: bool = False,
    discrete: bool = False,
) -> LossOut:
    """DDPG+BC: maximise the critic's value of the policy's action, plus ``alpha_bc`` * BC.

    With ``normalize`` the value term is made scale-free (``scaled_mean``), so ``alpha_bc``
    means the same whatever the value scale. ``q`` is a value to maximise (for a
    distance-based critic, pass ``-d``).
    """
    q_mean = q.mean()
    scale = q.detach().abs().mean() + 1e-6
    q_term = -scaled_mean(q, normalize=normalize, per_sample=per_sample)
    bc, bc_metrics = behaviour_cloning_loss(actions_pi, actions_data, discrete=discrete)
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
        **stats("her/reward", reward),
    }


def trajectory_bounded_target(
    target: torch.Tensor, goal_costs: torch.Tensor, future: torch.Tensor
) -> LossOut:
    """The TD target raised to ``-goal_cost`` where the goal lies later in the transition's own
    trajectory (``future``): following the logged actions reaches the goal at that cost, every
    step cost is positive and the success bonus non-negative, so ``Q(s, a, g) >= -goal_cost``.
    Value then reaches far goals in one step instead of thousands of TD backups."""
    bound = torch.where(future, -goal_costs, torch.full_like(target, -torch.inf))
    out = torch.maximum(target, bound)
    return out, {"critic/trajectory_bound_frac": (bound > target).float().mean().detach()}


def twin_q_loss(q: torch.Tensor, target: torch.Tensor) -> LossOut:
    """``sum_e E(Q_e(s, a, g) - y)^2`` for an ensemble ``q`` (E, B) and a constant target ``y``."""
    td = q - target.detach().unsqueeze(0)
    loss = td.square().mean(-1).sum()
    return loss, {
        "critic/td_mse": td.detach().square().mean(),
        **stats("critic/q", q[0]),
        **stats("critic/target", target),
        "critic/ensemble_gap": (q.max(0).values - q.min(0).values).detach().mean(),
    }


def quasimetric_dynamics_loss(
    d_pred_to_next: torch.Tensor, d_next_to_pred: torch.Tensor, *, prefix: str = "dynamics"
) -> LossOut:
    """``E[d(T(z, a), z')^2 + d(z', T(z, a))^2] / 2``: QRL's latent dynamics loss.

    The error is measured by the critic's own quasimetric in both directions, so the predicted
    latent must be where the critic cannot tell it from the true successor. By the triangle
    inequality it bounds what an actor planning through T cares about:
    ``-d(z', T) <= d(T, g) - d(z', g) <= d(T, z')`` for every goal g.
    """
    loss = (d_pred_to_next.square() + d_next_to_pred.square()).mean() / 2
    return loss, {
        f"{prefix}/loss": loss.detach(),
        f"{prefix}/d_pred_to_next": d_pred_to_next.detach().mean(),
        f"{prefix}/d_next_to_pred": d_next_to_pred.detach().mean(),
    }


def global_push_loss(d_random: torch.Tensor, *, beta: float, offset: float) -> LossOut:
    """Maximise ``d`` on random pairs through ``softplus(offset - d; beta)``, as QRL does.

    The gradient is ``-sigmoid(beta * (offset - d))``: nearly constant while ``d << offset`` and
    fading beyond, so far pairs stop being pushed once they are far enough (bounded objective).
    """
    loss = F.softplus(offset - d_random, beta=beta).mean()
    metrics = {"critic/push": loss.detach(), **stats("critic/d_random", d_random)}
    return loss, metrics


def local_constraint_loss(
    d_local: torch.Tensor, costs: torch.Tensor, *, epsilon: float, multiplier: torch.Tensor
) -> ConstrainedLoss:
    """Penalty ``lambda * E[relu(d(s, s') - c)^2]`` for the constraint ``E[...] <= epsilon^2``.

    ``multiplier`` is used as a constant here (its ascent step is ``DualMultiplier``'s own loss,
    fed the returned ``violation`` = ``E[...] - epsilon^2``, positive when the constraint is
    broken; it is also logged as ``lagrange/local_violation``).
    """
    sq_dev = F.relu(d_local - costs).square().mean()
    lam = multiplier.detach()
    loss = lam * sq_dev
    metrics = {
        "critic/local_sq_dev": sq_dev.detach(),
        "lagrange/local_violation": (sq_dev - epsilon**2).detach(),
        "lagrange/local": lam,
        **stats("critic/d_local", d_local),
        "critic/local_excess_frac": (d_local > costs).float().mean().detach(),
    }
    return ConstrainedLoss(loss, metrics["lagrange/local_violation"], metrics)


def constraint_value_targets(
    entries: torch.Tensor, next_values: torch.Tensor, gamma: float
) -> torch.Tensor:
    """TD targets of the constraint-cost critic: ``e + (1 - e) * gamma * V_c(s')``.

    ``e`` is 1 where s -> s' entered a hazard: the discounted chance of an entry ahead. An
    entry ends the sum (what follows is the next violation's business, and counting it would
    make a critic learn that standing inside a hazard is safe to stay in)."""
    e = entries.to(next_values.dtype)
    return e + (1.0 - e) * gamma * next_values


def expectile_loss(diff: torch.Tensor, expectile: float) -> torch.Tensor:
    """``E[|tau - 1(diff < 0)| * diff^2]`` with ``diff = target - value`` (IQL's value loss).

    A low ``tau`` weighs targets below the value more, so the value follows the low end of the
    targets: for a constraint cost, the safest action the data shows from that state."""
    weight = torch.where(diff < 0, 1.0 - expectile, expectile)
    return (weight * diff.square()).mean()
