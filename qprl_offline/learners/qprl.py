"""QPRL: Quasi-Potential RL as a LightningModule (DESIGN.md section 4).

``d(s, g) = Phi(f(g)) - Phi(f(s)) + Psi(f(s) -> f(g))`` with ``Psi`` a quasimetric head, trained
offline on ``GoalBatch`` es; a deterministic actor is trained through the latent transition
``T`` with a Lyapunov penalty on ``Phi``. The config is a frozen nested dataclass; checkpoints
store it as plain dicts so they load with ``torch.load(weights_only=True)``.

One backward pass per step: the actor's path through ``T``, ``Phi`` and ``Psi`` runs with the
critic's parameters frozen (so it trains only the actor, against the critic as it was before the
step, as OGBench's QRL does), and the multipliers' ascent terms ride along. A single Adam with
three named parameter groups (critic, actor, lagrange; each with its own learning rate) does the
update. Adam's state is per parameter, so this is the same update as three Adams; it keeps
Lightning's ``global_step`` equal to the number of training steps (in manual optimisation
Lightning counts every ``optimizer.step()`` call as a step).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch
from torch import nn

from qprl_offline.data.batch import GoalBatch
from qprl_offline.errors import QPRLError
from qprl_offline.learners import qprl_losses as losses
from qprl_offline.learners.base import (
    DualMultiplier,
    FrozenView,
    GoalPolicy,
    OptimConfig,
    build_config,
    config_to_dict,
    frozen,
)
from qprl_offline.learners.constraint_critic import ConstraintValue, ConstraintValueConfig
from qprl_offline.learners.latent import LatentGoalLearner, LatentNetworkConfig
from qprl_offline.learners.losses import (
    LossOut,
    global_push_loss,
    local_constraint_loss,
    quasimetric_dynamics_loss,
)
from qprl_offline.models.quasimetric import PotentialHead

LEARNER_NAME = "qprl"
LYAPUNOV_SIGNALS = ("potential", "constraint_critic")


# ---------------------------------------------------------------------- config


@dataclass(frozen=True)
class NetworkConfig(LatentNetworkConfig):
    """Sizes and kinds of every network: the shared latent parts plus the potential Phi. The
    head is the residual Psi: 'iqe', 'mrn' (quasimetrics) or 'metric' (symmetric; the
    ablation)."""

    potential_hidden: tuple[int, ...] = (256,)
    """Hidden widths of the potential head Phi (ignored when linear_potential)."""
    linear_potential: bool = False
    """Ablation 'linear Phi': Phi(z) = w.z + b."""


@dataclass(frozen=True)
class DynamicsConfig:
    """Latent transition loss L_T and its anti-collapse term (paper appendix A.3)."""

    weight: float = 1.0
    """Weight of L_T (with its contrastive term) in the critic loss."""
    contrastive: str = "infonce"
    """Anti-collapse term: 'infonce' (in-batch successors as negatives), 'hinge' or 'none'."""
    contrastive_weight: float = 0.1
    """Weight of the contrastive term relative to the squared prediction error."""
    temperature: float = 1.0
    """InfoNCE temperature on squared latent distances."""
    margin: float = 1.0
    """Hinge margin: squared latent distance a random successor must keep from a prediction."""
    quasimetric_weight: float = 0.0
    """Weight of QRL's dynamics term ``E[d(T(z, a), z')^2 + d(z', T(z, a))^2] / 2`` (the error
    in the learned distance itself, both ways). L_T in latent L2 does not bound how far
    ``d(T(z, a), g)`` strays from ``d(z', g)``, which is all the actor sees; this term does (by
    the triangle inequality). 0 keeps the paper's L_T alone."""


@dataclass(frozen=True)
class CriticConfig:
    """The quasimetric critic d. Distances are in units of the median step cost."""

    push_weight: float = 1.0
    """Weight of the global push on random pairs."""
    push_beta: float = 0.01
    """Softplus sharpness of the push; smaller is smoother (QRL maze2d: 0.01)."""
    push_offset: float = 500.0
    """Distance (in median steps) beyond which random pairs are no longer pushed apart."""
    constraint: bool = True
    """Local constraint E[relu(d(s, s') - c)^2] <= eps^2; False is the 'no constraint' ablation."""
    epsilon: float = 0.25
    """Allowed RMS excess of d(s, s') over the step cost (median steps)."""
    multiplier_init: float = 0.01
    """Initial Lagrange multiplier of the local constraint."""
    multiplier_mode: str = "softplus"
    """'softplus' (lambda = softplus(raw)), 'projected' (lambda = raw, clamped at 0) or 'log'
    (lambda = exp(raw), kept in [multiplier_floor, 1e3]; see ``DualMultiplier``)."""
    multiplier_floor: float = 1e-3
    """The smallest lambda of a 'log' multiplier (unused by the other modes)."""
    trajectory: str = "one_sided"
    """Section 4.2 term on in-trajectory goals: 'one_sided' (d <= c_traj), 'two_sided' (d = c_traj,
    as the paper writes it) or 'off'. One-sided is the default: an observed trajectory cost only
    bounds the optimal cost from above (noisy data takes detours), and it measured better on
    PointMaze UMaze asym (300k-step dataset, 3000 steps, seed 0, 50 task episodes): success 0.92
    vs 0.84, cost / C* 2.27 vs 2.76, hazard entries 0.9 vs 1.1 per episode."""
    trajectory_weight: float = 0.01
    """Weight of the trajectory-cost term (its residuals are in median steps, so squared large)."""
    nonnegativity_weight: float = 1.0
    """Weight of E[relu(-d)] over every pair the critic sees."""
    tiebreak_weight: float = 0.1
    """Weight of the Phi tie-break: Phi(g) - Phi(s) regresses onto (d(s, g) - d(g, s)) / 2."""


@dataclass(frozen=True)
class ActorConfig:
    """Deterministic tanh actor trained through T (DDPG+BC) with the Lyapunov layer."""

    alpha_bc: float = 0.3
    """Weight of the behaviour-cloning term |pi(s, g) - a|^2 (against the normalised d term).
    UMaze, 3000 steps: 0.003 -> 0.42 success, 0.03 -> 0.78, 0.1 -> 0.82, 0.3 -> 0.86."""
    normalize_distance: bool = True
    """Divide the d term by its detached mean |d| (OGBench's QRL), so alpha_bc is scale free."""
    normalize_per_sample: bool = False
    """With normalize_distance: divide each pair's d by its own detached |d| + 1 instead, so
    pairs near their goal weigh as much as far ones (on Large the batch mean is ~100 median
    steps, and one step from a goal the d term is a hundredth of behaviour cloning's)."""
    act_by: str = "actor"
    """How ``act`` picks an action: 'actor' (the trained policy), or, for discrete actions,
    'model': the action whose predicted successor T(f(s), a) the learned distance puts closest
    to the goal (one step of planning through the latent model; a deterministic actor that
    bumps into a wall stays stuck there, a step that closes d never does)."""
    lyapunov: bool = True
    """Lyapunov layer on/off (off is the 'no Lyapunov layer' ablation; breaks are still logged)."""
    lyapunov_signal: str = "potential"
    """What the Lyapunov layer watches: 'potential' (the paper's Phi(s') <= Phi(s) + eps_L) or
    'constraint_critic' (Q_c(s, pi(s, g)) <= max(constraint_delta, the lowest Q_c any action
    reaches at s): no riskier than delta, or than the safest action where none is that safe;
    Q_c is trained beside the critic from the logged hazard entries; see
    learners/constraint_critic.py). Phi is smooth and goal-independent and barely rises on a
    hazard-entering step, so only the second one sees hazards coming."""
    constraint_delta: float = 0.05
    """delta: the largest Q_c (discounted entry chance) an action may have before the
    'constraint_critic' penalty starts."""
    constraint_candidates: int = 8
    """Random actions per state that, with the policy's and the logged one, estimate the
    lowest Q_c reachable there (the 'constraint_critic' penalty asks no more than that)."""
    lyapunov_epsilon: float = 5.0
    """eps_L: allowed rise of Phi per step (median steps) before the penalty starts. A fast
    uphill step raises the true potential by ~2.5 median steps and a hazard entry by ~80, so 5
    lets the policy climb but not enter hazards (UMaze, 3000 steps: hazard entries per episode
    0.12 at 5 vs 0.9 at 1)."""
    lyapunov_tolerance: float = 0.01
    """The multiplier ascends while E[relu(Phi(s') - Phi(s) - eps_L)] exceeds this."""
    multiplier_init: float = 0.1
    """Initial Lyapunov multiplier lambda_L."""
    multiplier_mode: str = "softplus"
    """'softplus', 'projected' or 'log', as for the critic's multiplier."""
    multiplier_floor: float = 1e-3
    """The smallest lambda_L of a 'log' multiplier."""


@dataclass(frozen=True)
class QPRLOptimConfig(OptimConfig):
    """Learning rates and update options (critic: encoder, T, Phi and Psi)."""

    compile: bool = False
    """torch.compile a training step's losses, forward and backward, as one graph (the first
    step compiles for ~25-60 s on CPU; scripts/bench_train.py --compile measures the gain)."""


@dataclass(frozen=True)
class ShieldConfig:
    """Run-time shield: pick among K candidate actions with T and Phi (beyond the paper)."""

    enabled: bool = False
    """Use the shield in act() by default."""
    candidates: int = 16
    """K: the policy's action plus K - 1 Gaussian perturbations of it."""
    noise_std: float = 0.3
    """Std of the perturbations (actions live in [-1, 1])."""
    prefer_policy: bool = True
    """Keep the policy's own action whenever it is safe; only unsafe ones are replaced (by the
    safe candidate with the lowest d). False always takes the lowest-d safe candidate, which on
    UMaze (12k steps) dropped success from 0.78 to 0.34: one-step greedy d through T is a worse
    controller than the trained actor, so the shield is kept a pure safety filter."""
    seed: int = 0
    """Seed of the perturbation generator."""


@dataclass(frozen=True)
class QPRLConfig:
    """Everything that defines a QPRL model, grouped by part."""

    network: NetworkConfig = field(default_factory=NetworkConfig)
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)
    critic: CriticConfig = field(default_factory=CriticConfig)
    actor: ActorConfig = field(default_factory=ActorConfig)
    optim: QPRLOptimConfig = field(default_factory=QPRLOptimConfig)
    shield: ShieldConfig = field(default_factory=ShieldConfig)
    safety: ConstraintValueConfig = field(default_factory=ConstraintValueConfig)
    """The constraint-cost critic Q_c, trained when actor.lyapunov_signal is
    'constraint_critic'."""

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Plain nested dict (tuples as lists), safe for hparams and weights_only loading."""
        return config_to_dict(self)


def config_from_dict(sections: Mapping[str, Any]) -> QPRLConfig:
    """A QPRLConfig from a mapping of sections (as in a ``model:`` block; ``seed`` and ``spec``
    are ignored), with a QPRLError naming any unknown section or key."""
    cfg = build_config(
        QPRLConfig, {k: v for k, v in sections.items() if k not in ("seed", "spec")}, "QPRL"
    )
    _validate_config(cfg)
    return cfg


def _validate_config(cfg: QPRLConfig) -> None:
    checks = [
        (cfg.network.head in ("iqe", "mrn", "metric"), "network.head must be iqe, mrn or metric"),
        (
            cfg.critic.trajectory in losses.TRAJECTORY_MODES,
            f"critic.trajectory must be one of {losses.TRAJECTORY_MODES}",
        ),
        (
            cfg.dynamics.contrastive in losses.CONTRASTIVE_KINDS,
            f"dynamics.contrastive must be one of {losses.CONTRASTIVE_KINDS}",
        ),
        (cfg.critic.epsilon > 0, "critic.epsilon must be > 0"),
        (cfg.dynamics.quasimetric_weight >= 0, "dynamics.quasimetric_weight must be >= 0"),
        (cfg.critic.push_beta > 0, "critic.push_beta must be > 0"),
        (cfg.shield.candidates >= 1, "shield.candidates must be >= 1"),
        (
            cfg.actor.lyapunov_signal in LYAPUNOV_SIGNALS,
            f"actor.lyapunov_signal must be one of {LYAPUNOV_SIGNALS}",
        ),
        (0.0 <= cfg.actor.constraint_delta <= 1.0, "actor.constraint_delta must lie in [0, 1]"),
        (cfg.actor.constraint_candidates >= 0, "actor.constraint_candidates must be >= 0"),
        (
            cfg.network.head != "iqe" or cfg.network.head_dim % cfg.network.head_components == 0,
            "network.head_dim must be divisible by network.head_components for IQE",
        ),
        (
            cfg.network.head != "mrn" or cfg.network.head_dim % 2 == 0,
            "network.head_dim must be even for MRN",
        ),
    ]
    for ok, message in checks:
        if not ok:
            raise QPRLError(f"Invalid QPRL config: {message}.")


# ---------------------------------------------------------------------- the module


class ThroughModel(nn.Module):
    """``(d(T(z, a) -> g), Phi(T(z, a)))`` of actions ``a``: what the actor is trained on, the
    critic's view of where an action leads. QPRL calls it through a :class:`FrozenView`, so
    the actor's loss trains the actor alone."""

    def __init__(self, transition: nn.Module, potential: nn.Module, residual: nn.Module):
        super().__init__()
        self.transition, self.potential, self.residual = transition, potential, residual

    def forward(self, z: torch.Tensor, actions: torch.Tensor, phi_goal: torch.Tensor,
                p_goal: torch.Tensor) -> torch.Tensor:
        z_hat = self.transition(z, actions)
        phi_hat = self.potential(z_hat)
        d = phi_goal - phi_hat + self.residual.distance(self.residual.project(z_hat), p_goal)
        return torch.stack([d, phi_hat])


class QPRL(LatentGoalLearner):
    """Quasi-Potential RL. Build with ``QPRL.from_datamodule(dm)`` or through ``qprl fit``.

    Args:
        network, dynamics, critic, actor, optim, shield: config sections (dataclasses; plain
            dicts with the same keys are accepted, which is how checkpoints store them).
        seed: seed of the weight initialisation (the data stream has its own, in the data module).
        spec: the data's dims and statistics (``base.data_spec(dm)``); ``qprl fit`` links it
            from the data module.
    """

    learner_name = LEARNER_NAME
    display_name = "QPRL"
    config_type = QPRLConfig
    progress_keys = {"d": "critic/d_random_mean", "lam": "lagrange/local", "mse": "dynamics/mse"}
    val_keys = (
        "critic/loss",
        "critic/d_random_mean",
        "critic/local_sq_dev",
        "critic/traj_residual",
        "dynamics/mse",
        "actor/d",
        "actor/bc_mse",
        "actor/lyapunov_break_frac",
    )

    def __init__(
        self,
        network: NetworkConfig = NetworkConfig(),  # noqa: B008 - frozen, so a shared default is safe
        dynamics: DynamicsConfig = DynamicsConfig(),  # noqa: B008
        critic: CriticConfig = CriticConfig(),  # noqa: B008
        actor: ActorConfig = ActorConfig(),  # noqa: B008
        optim: QPRLOptimConfig = QPRLOptimConfig(),  # noqa: B008
        shield: ShieldConfig = ShieldConfig(),  # noqa: B008
        safety: ConstraintValueConfig = ConstraintValueConfig(),  # noqa: B008
        seed: int = 0,
        spec: dict[str, Any] | None = None,
    ):
        sections = {"network": network, "dynamics": dynamics, "critic": critic, "actor": actor,
                    "optim": optim, "shield": shield, "safety": safety}
        super().__init__(sections, seed=seed, spec=spec)
        _validate_config(self.config)
        self.check_act_by()
        cfg, sp = self.config, self.spec
        net = cfg.network
        with self.seeded():
            self.encoder = net.encoder(sp)
            self.transition = net.transition(sp)
            self.potential = PotentialHead(net.latent_dim, linear=net.linear_potential,
                                           hidden=net.potential_hidden, **net.mlp_kwargs())
            self.residual = net.distance_head()
            self.actor = net.actor(sp)
            self.constraint: ConstraintValue | None = (
                ConstraintValue(cfg.safety, sp["obs_mean"], sp["obs_std"], sp["action_dim"])
                if cfg.actor.lyapunov_signal == "constraint_critic" else None
            )
        self.local_multiplier = DualMultiplier(
            cfg.critic.multiplier_init, cfg.critic.multiplier_mode,
            min_value=cfg.critic.multiplier_floor,
        )
        self.lyapunov_multiplier = DualMultiplier(
            cfg.actor.multiplier_init, cfg.actor.multiplier_mode,
            min_value=cfg.actor.multiplier_floor,
        )
        self._shield_generator: torch.Generator | None = None
        self._policies: dict[bool, GoalPolicy] = {}
        # The critic as the actor sees it. A view, not a submodule: state_dict keys stay
        # those of the networks, so checkpoints load with or without compile.
        self._through_model = FrozenView(
            ThroughModel(self.transition, self.potential, self.residual))
        if cfg.optim.compile:
            self.compute_losses = torch.compile(self.compute_losses)  # type: ignore[method-assign]

    # ------------------------------------------------------------------ distances

    def critic_modules(self) -> list[nn.Module]:
        return [self.encoder, self.transition, self.potential, self.residual]

    @torch.no_grad()
    def constraint_values(self, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Q_c for (N, obs_dim) observations and (N, K, act_dim) or (N, act_dim) actions, so
        the model shields itself (``qprl eval CKPT --shield-critic CKPT``)."""
        if self.constraint is None:
            raise QPRLError(
                "This QPRL model has no constraint-cost critic (it was trained with "
                "actor.lyapunov_signal: potential). Shield it with a separate one: "
                "qprl fit --config trainers/constraint-critic-<maze>.yaml."
            )
        return self.constraint.q_numpy(observations, actions)

    def goal_code(self, z: torch.Tensor) -> torch.Tensor:
        """[Phi(z), Psi's projection of z]."""
        return torch.cat([self.potential(z).unsqueeze(-1), self.residual.project(z)], -1)

    def code_distance(self, sources: torch.Tensor, codes: torch.Tensor) -> torch.Tensor:
        return (codes[..., 0] - sources[..., 0]
                + self.residual.distance(sources[..., 1:], codes[..., 1:]))

    def latent_distance(self, z_s: torch.Tensor, z_g: torch.Tensor) -> torch.Tensor:
        """d in latent space: Phi(z_g) - Phi(z_s) + Psi(z_s -> z_g), broadcasting."""
        return (
            self.potential(z_g)
            - self.potential(z_s)
            + self.residual.distance(self.residual.project(z_s), self.residual.project(z_g))
        )

    # ------------------------------------------------------------------ losses

    def compute_losses(
        self, batch: GoalBatch
    ) -> tuple[dict[str, torch.Tensor], dict[str, torch.Tensor]]:
        """All of one step's losses (weighted, to be summed) and metrics. No backward here."""
        cfg = self.config
        n = batch.batch_size
        costs = batch.costs * self.cost_scale
        goal_costs = batch.goal_costs * self.cost_scale

        # One pass per distinct batch of states, then every pair from the same projections.
        states = torch.cat(
            [batch.observations, batch.next_observations, batch.goals, batch.random_goals]
        )
        z = self.encoder(states)
        z_s, z_n, z_g, _ = z.split(n)
        phi_s, phi_n, phi_g, phi_r = self.potential(z).split(n)
        p_s, p_n, p_g, p_r = self.residual.project(z).split(n)
        psi = self.residual.distance(
            torch.cat([p_s, p_s, p_r, p_s]), torch.cat([p_n, p_r, p_s, p_g])
        )
        psi_local, psi_sr, psi_rs, psi_sg = psi.split(n)
        d_local = phi_n - phi_s + psi_local
        d_sr = phi_r - phi_s + psi_sr
        d_rs = phi_s - phi_r + psi_rs
        d_sg = phi_g - phi_s + psi_sg

        terms: dict[str, torch.Tensor] = {}
        metrics: dict[str, torch.Tensor] = {}

        def add(name: str, weight: float, out: LossOut) -> None:
            loss, m = out
            terms[name] = weight * loss
            metrics.update(m)

        c, a = cfg.critic, cfg.actor
        z_pred = self.transition(z_s, batch.actions)
        add(
            "dynamics",
            cfg.dynamics.weight,
            losses.dynamics_loss(
                z_pred,
                z_n,
                contrastive=cfg.dynamics.contrastive,
                contrastive_weight=cfg.dynamics.contrastive_weight,
                temperature=cfg.dynamics.temperature,
                margin=cfg.dynamics.margin,
            ),
        )
        add(
            "push",
            c.push_weight,
            global_push_loss(d_sr, beta=c.push_beta, offset=c.push_offset),
        )
        local_multiplier = self.local_multiplier.value()
        local = local_constraint_loss(
            d_local, costs, epsilon=c.epsilon, multiplier=local_multiplier
        )
        add("local", 1.0 if c.constraint else 0.0, (local.loss, local.metrics))
        add(
            "trajectory",
            c.trajectory_weight,
            losses.trajectory_cost_loss(
                d_sg, goal_costs, batch.goal_in_trajectory, mode=c.trajectory
            ),
        )
        add(
            "nonnegativity",
            c.nonnegativity_weight,
            losses.nonnegativity_loss(torch.cat([d_local, d_sr, d_rs, d_sg])),
        )
        add("tiebreak", c.tiebreak_weight, losses.potential_tiebreak_loss(phi_s, phi_r, d_sr, d_rs))
        if cfg.dynamics.quasimetric_weight > 0:
            phi_pred, p_pred = self.potential(z_pred), self.residual.project(z_pred)
            psi_pn, psi_np = self.residual.distance(
                torch.cat([p_pred, p_n]), torch.cat([p_n, p_pred])).split(n)
            add(
                "dynamics_quasimetric",
                cfg.dynamics.quasimetric_weight,
                quasimetric_dynamics_loss(phi_n - phi_pred + psi_pn, phi_pred - phi_n + psi_np,
                                          prefix="dynamics/quasimetric"),
            )
        metrics.update(
            {
                "critic/d_goal_mean": d_sg.detach().mean(),
                "critic/phi_std": phi_s.detach().std(),
                "critic/alpha_maxmean": torch.sigmoid(self.residual.raw_alpha).detach()
                if hasattr(self.residual, "raw_alpha")
                else d_sg.new_zeros(()),
            }
        )

        # Actor: through the frozen critic, from detached latents; on its own goals if the
        # batch has them (one more encoder pass, without gradient).
        phi_pg, p_pg = phi_g.detach(), p_g.detach()
        if batch.actor_goals is not None:
            with torch.no_grad():
                z_pg = self.encoder(batch.actor_goals)
                phi_pg, p_pg = self.potential(z_pg), self.residual.project(z_pg)
        z_actor = z_s.detach()
        space = self.action_space
        a_pi = self.actor(batch.observations, batch.policy_goals)
        d_pi, phi_hat = space.expected(
            lambda act: self._through_model(z_actor, act, phi_pg, p_pg), a_pi)
        if self.constraint is not None:
            add("constraint", 1.0, self.constraint.loss(batch))
            with frozen(self.constraint):
                q_c = space.expected(lambda act: self.constraint.q(batch.observations, act), a_pi)
                excess = losses.constraint_excess(
                    q_c, a.constraint_delta, floor=self._reachable_floor(batch, a_pi))
        else:
            excess = losses.potential_excess(phi_hat, phi_s.detach(), a.lyapunov_epsilon)
        lyapunov_multiplier = self.lyapunov_multiplier.value()
        actor = losses.actor_loss(
            d_pi,
            a_pi,
            batch.actions,
            excess,
            alpha_bc=a.alpha_bc,
            normalize=a.normalize_distance,
            per_sample=a.normalize_per_sample,
            lyapunov_tolerance=a.lyapunov_tolerance,
            multiplier=lyapunov_multiplier if a.lyapunov else None,
            discrete=space.discrete,
        )
        add("actor", 1.0, (actor.loss, actor.metrics))

        # Dual ascent on both multipliers (its gradient only reaches the multipliers).
        ascent = d_sg.new_zeros(())
        if c.constraint:
            ascent = ascent + self.local_multiplier.ascent_loss(local.violation)
        if a.lyapunov:
            ascent = ascent + self.lyapunov_multiplier.ascent_loss(actor.violation)
        terms["lagrange"] = ascent
        metrics["lagrange/local"] = local_multiplier.detach()
        metrics["lagrange/lyapunov"] = lyapunov_multiplier.detach()
        critic_loss = sum(v for k, v in terms.items() if k not in ("actor", "lagrange"))
        metrics["critic/loss"] = critic_loss.detach()
        return terms, metrics

    @torch.no_grad()
    def _reachable_floor(self, batch: GoalBatch, a_pi: torch.Tensor) -> torch.Tensor:
        """Per state, the lowest Q_c among the policy's action, the logged one and
        ``actor.constraint_candidates`` uniform random actions (drawn from the learner's own
        noise stream), or every action of a discrete space: what the constraint may ask of
        the actor at that state."""
        assert self.constraint is not None
        n, dim = a_pi.shape
        if self.action_space.discrete:
            every = torch.eye(dim, dtype=a_pi.dtype, device=a_pi.device)
            return self.constraint.q(batch.observations[:, None], every.expand(n, dim, dim)
                                     ).min(1).values
        k = self.config.actor.constraint_candidates
        random = (2.0 * torch.rand((n, k, dim), generator=self.noise_generator) - 1.0
                  ).to(a_pi.device)
        candidates = torch.cat([a_pi.detach()[:, None], batch.actions[:, None], random], 1)
        return self.constraint.q(batch.observations[:, None], candidates).min(1).values

    # ------------------------------------------------------------------ optimisation

    def param_groups(self) -> list[tuple[str, list[nn.Parameter], float]]:
        o = self.config.optim
        critic = [p for m in self.critic_modules() for p in m.parameters()]
        if self.constraint is not None:
            critic += [p for p in self.constraint.parameters() if p.requires_grad]
        multipliers = [*self.local_multiplier.parameters(), *self.lyapunov_multiplier.parameters()]
        return [
            ("critic", critic, o.critic_lr),
            ("actor", list(self.actor.parameters()), o.actor_lr),
            ("lagrange", multipliers, o.multiplier_lr),
        ]

    def after_update(self) -> None:
        self.local_multiplier.project_()
        self.lyapunov_multiplier.project_()
        if self.constraint is not None:
            self.constraint.update_target()

    # ------------------------------------------------------------------ acting

    def act_states(
        self, obs: torch.Tensor, goal_state: torch.Tensor, *, shield: bool | None = None
    ) -> torch.Tensor:
        """Actions for observations and goal *states* (torch in, torch out)."""
        use_shield = self.config.shield.enabled if shield is None else shield
        if not use_shield:
            return self.policy_actions(obs, goal_state)
        return self.shielded_actions(obs, goal_state)[0]

    @torch.no_grad()
    def shielded_actions(
        self, obs: torch.Tensor, goal_state: torch.Tensor
    ) -> tuple[torch.Tensor, dict[str, torch.Tensor]]:
        """The run-time shield: K candidates (every action of a discrete space), drop those with
        Phi(T(z, a)) > Phi(z) + eps_L, take the lowest d(T(z, a), g) among the rest, or the least
        violating if none is safe."""
        s, eps = self.config.shield, self.config.actor.lyapunov_epsilon
        if self._shield_generator is None or self._shield_generator.device != obs.device:
            self._shield_generator = torch.Generator(device=obs.device).manual_seed(s.seed)
        base = self.actor(obs, goal_state)
        n, dim = base.shape
        if self.action_space.discrete:  # the greedy action first, then every action
            every = torch.eye(dim, dtype=base.dtype, device=obs.device)
            cand = torch.cat([every[base.argmax(-1)].unsqueeze(1), every.expand(n, dim, dim)], 1)
        else:
            noise = torch.randn(
                (n, s.candidates - 1, dim), generator=self._shield_generator, device=obs.device
            )
            cand = torch.cat(
                [base.unsqueeze(1), (base.unsqueeze(1) + s.noise_std * noise).clamp(-1, 1)], 1
            )
        k = cand.shape[1]
        z = self.encoder(obs)
        z_hat = self.transition(z.unsqueeze(1).expand(n, k, -1), cand)
        excess = self.potential(z_hat) - self.potential(z).unsqueeze(1) - eps
        d = self.latent_distance(z_hat, self.encoder(goal_state).unsqueeze(1))
        safe = excess <= 0
        best = torch.where(safe, d, torch.full_like(d, float("inf"))).argmin(1)
        if s.prefer_policy:
            best = torch.where(safe[:, 0], torch.zeros_like(best), best)
        choice = torch.where(safe.any(1), best, excess.argmin(1))
        rows = torch.arange(n, device=obs.device)
        info = {
            "candidates": cand,
            "excess": excess,
            "distance": d,
            "choice": choice,
            "policy_safe": safe[:, 0],
            "any_safe": safe.any(1),
        }
        return cand[rows, choice], info

    def policy(self, shield: bool | None = None) -> GoalPolicy:
        """The goal-policy protocol (numpy ``act(obs, desired_goal)``), optionally shielded."""
        use = self.config.shield.enabled if shield is None else bool(shield)
        if use not in self._policies:
            self._policies[use] = self.goal_policy(
                lambda o, g: self.act_states(o, g, shield=use))
        self._policies[use].device = self.device
        return self._policies[use]

    def act(
        self, observation: np.ndarray, desired_goal: np.ndarray, *, shield: bool | None = None
    ) -> np.ndarray:
        """Actions in [-1, 1] for (N, obs_dim) observations and (N, goal_dim) desired goals."""
        return self.policy(shield).act(observation, desired_goal)

    # ------------------------------------------------------------------ diagnostics (numpy)

    @torch.no_grad()
    def potential_of(self, observations: np.ndarray) -> np.ndarray:
        """Phi(f(s)) in cost units, for (N, obs_dim) observations."""
        obs = torch.as_tensor(np.asarray(observations, dtype=np.float32), device=self.device)
        return (self.potential(self.encoder(obs)) / self.cost_scale).cpu().numpy()


LEARNER = QPRL
"""The class ``qprl eval`` loads a ``'qprl'`` checkpoint with."""
