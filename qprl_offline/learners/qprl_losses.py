"""QPRL's own losses as small pure functions: tensors in, ``(loss, metrics)`` out.

None of them calls ``backward`` or touches a module: ``QPRL.training_step`` encodes a batch
once, calls these, sums the losses and logs the metrics. Every number with a meaning is an
argument (its default lives in the config dataclasses of ``qprl.py``), so each loss can be
checked against a hand-computed value.

Distances ``d`` are in *scaled* cost units (step costs times ``cost_scale``), see
``CriticConfig.cost_scale``. Metrics are detached tensors under namespaced keys. The terms
QRL shares (the global push and the local constraint) are in ``learners.losses``.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F

from qprl_offline.learners.losses import ConstrainedLoss, LossOut, Metrics, bc_error, scaled_mean

TRAJECTORY_MODES = ("one_sided", "two_sided", "off")
CONTRASTIVE_KINDS = ("infonce", "hinge", "none")


def dynamics_loss(
    z_pred: torch.Tensor,
    z_next: torch.Tensor,
    *,
    contrastive: str = "infonce",
    contrastive_weight: float = 0.1,
    temperature: float = 1.0,
    margin: float = 1.0,
) -> LossOut:
    """``L_T = E|T(f(s), a) - f(s')|^2`` plus the anti-collapse contrastive term (paper A.3).

    ``infonce``: each prediction must pick its own successor among the batch's successors, with
    logits ``-|z_pred_i - z_next_j|^2 / temperature``. ``hinge``: a squared hinge pushing the
    prediction at least ``margin`` (squared distance) away from a random other successor (the
    batch rolled by one). A collapsed encoder makes every successor look alike and pays for it.
    """
    if contrastive not in CONTRASTIVE_KINDS:
        raise ValueError(
            f"unknown contrastive kind {contrastive!r}; use one of {CONTRASTIVE_KINDS}"
        )
    sq_err = (z_pred - z_next).square().sum(-1)
    mse = sq_err.mean()
    metrics: Metrics = {"dynamics/mse": mse.detach()}
    loss = mse
    if contrastive == "infonce":
        # |a - b|^2 = |a|^2 + |b|^2 - 2 a.b, one matmul for all B x B pairs.
        sq = (
            z_pred.square().sum(-1, keepdim=True)
            + z_next.square().sum(-1).unsqueeze(0)
            - 2.0 * z_pred @ z_next.T
        )
        logits = -sq / temperature
        target = torch.arange(len(z_pred), device=z_pred.device)
        nce = F.cross_entropy(logits, target)
        loss = loss + contrastive_weight * nce
        metrics["dynamics/contrastive"] = nce.detach()
        metrics["dynamics/accuracy"] = (logits.argmax(-1) == target).float().mean().detach()
    elif contrastive == "hinge":
        neg = torch.roll(z_next, 1, dims=0)
        neg_sq = (z_pred - neg).square().sum(-1)
        hinge = F.relu(margin - neg_sq).square().mean()
        loss = loss + contrastive_weight * hinge
        metrics["dynamics/contrastive"] = hinge.detach()
        metrics["dynamics/negative_sq_dist"] = neg_sq.mean().detach()
    metrics["dynamics/latent_norm"] = z_next.detach().norm(dim=-1).mean()
    metrics["dynamics/loss"] = loss.detach()
    return loss, metrics


def trajectory_cost_loss(
    d_goal: torch.Tensor, goal_costs: torch.Tensor, in_trajectory: torch.Tensor, *, mode: str
) -> LossOut:
    """Section 4.2's regression of ``d(s, g)`` onto the observed trajectory cost ``s -> g``.

    Only pairs whose goal lies later in ``s``'s own trajectory count (there the observed cost is
    an upper bound on the optimal one). ``two_sided`` is the paper's squared error;
    ``one_sided`` penalises only ``d > c_traj``, i.e. it enforces the upper bound and leaves
    ``d`` free to be smaller (the logged trajectory may be a detour).
    """
    if mode not in TRAJECTORY_MODES:
        raise ValueError(f"unknown trajectory mode {mode!r}; use one of {TRAJECTORY_MODES}")
    mask = in_trajectory.to(d_goal.dtype)
    count = mask.sum().clamp_min(1.0)
    residual = d_goal - goal_costs
    metrics: Metrics = {
        "critic/traj_residual": ((residual * mask).sum() / count).detach(),
        "critic/traj_over_frac": (((residual > 0).to(mask.dtype) * mask).sum() / count).detach(),
        "critic/traj_pairs": mask.mean().detach(),
    }
    if mode == "off":
        return d_goal.new_zeros(()), metrics
    err = F.relu(residual) if mode == "one_sided" else residual
    loss = (err.square() * mask).sum() / count
    metrics["critic/traj"] = loss.detach()
    return loss, metrics


def nonnegativity_loss(d: torch.Tensor) -> LossOut:
    """``E[relu(-d)]``: ``d`` is not non-negative by construction (Phi can go either way)."""
    loss = F.relu(-d).mean()
    metrics = {
        "critic/negative": loss.detach(),
        "critic/negative_frac": (d < 0).float().mean().detach(),
    }
    return loss, metrics


def potential_tiebreak_loss(
    phi_s: torch.Tensor, phi_g: torch.Tensor, d_sg: torch.Tensor, d_gs: torch.Tensor
) -> LossOut:
    """Make ``Phi(g) - Phi(s)`` carry the antisymmetric part ``(d(s, g) - d(g, s)) / 2``.

    The target is a constant (stop-gradient on ``d``), so this only moves ``Phi``; the critic's
    other terms then re-fit ``Psi`` around it, which leaves ``Psi`` with the round-trip
    (dissipated) part. Its value is the mean squared antisymmetric part left in ``Psi``.
    """
    target = ((d_sg - d_gs) / 2).detach()
    loss = (phi_g - phi_s - target).square().mean()
    metrics = {"critic/tiebreak": loss.detach(), "critic/antisymmetric_abs": target.abs().mean()}
    return loss, metrics


def potential_excess(phi_next: torch.Tensor, phi_now: torch.Tensor,
                     epsilon: float) -> torch.Tensor:
    """``relu(Phi(T(f(s), pi)) - Phi(f(s)) - eps_L)``: the paper's Lyapunov condition on the
    task potential (Algorithm 1, Eq. 7), broken where Phi rises more than eps_L in a step."""
    return F.relu(phi_next - phi_now - epsilon)


def constraint_excess(q_c: torch.Tensor, delta: float,
                      floor: torch.Tensor | None = None) -> torch.Tensor:
    """``relu(Q_c(s, pi(s, g)) - max(delta, floor))``: the condition on the constraint-cost
    value (Chow et al. 2018), broken where the action's discounted chance of a hazard entry
    exceeds delta. ``floor`` is the lowest Q_c any action reaches at s: a state already
    committed to an entry (the ball too fast to stop) is not held to what no action can
    reach, so the constraint stays feasible and its multiplier bounded."""
    bound = torch.full_like(q_c, delta) if floor is None else floor.clamp_min(delta)
    return F.relu(q_c - bound)


def actor_loss(
    d_pi: torch.Tensor,
    actions_pi: torch.Tensor,
    actions_data: torch.Tensor,
    lyapunov_excess: torch.Tensor,
    *,
    alpha_bc: float,
    normalize: bool,
    per_sample: bool = False,
    lyapunov_tolerance: float,
    multiplier: torch.Tensor | None,
    discrete: bool = False,
) -> ConstrainedLoss:
    """DDPG+BC through the latent model, with the Lyapunov penalty.

    ``d_pi = d(T(f(s), pi(s, g)) -> g)``; with ``normalize`` it is divided by its detached mean
    magnitude (as OGBench's QRL does), or with ``per_sample`` each pair by its own
    (``losses.scaled_mean``), so that ``alpha_bc`` means the same on every dataset.
    The Lyapunov term is ``lambda_L * E[excess]`` with the excess of ``potential_excess`` or
    ``constraint_excess``; the constraint its multiplier ascends on is ``E[excess] <=
    lyapunov_tolerance`` (the returned violation is ``E[excess] - lyapunov_tolerance``). Pass
    ``multiplier=None`` for the "no Lyapunov layer" ablation (the break rate is still logged).
    """
    d_mean = d_pi.mean()
    d_term = scaled_mean(d_pi, normalize=normalize, per_sample=per_sample)
    bc = bc_error(actions_pi, actions_data, discrete=discrete).mean()
    excess = lyapunov_excess
    lyap = excess.mean()
    loss = d_term + alpha_bc * bc
    metrics: Metrics = {
        "actor/d": d_mean.detach(),
        "actor/bc_mse": bc.detach(),
        "actor/lyapunov_excess": lyap.detach(),
        "actor/lyapunov_break_frac": (excess > 0).float().mean().detach(),
        "lagrange/lyapunov_violation": (lyap - lyapunov_tolerance).detach(),
    }
    if multiplier is not None:
        lam = multiplier.detach()
        loss = loss + lam * lyap
        metrics["lagrange/lyapunov"] = lam
    metrics["actor/loss"] = loss.detach()
    return ConstrainedLoss(loss, metrics["lagrange/lyapunov_violation"], metrics)
