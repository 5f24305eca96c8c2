"""A run-time shield for any goal policy, driven by a constraint-cost critic Q_c(s, a).

Each step the policy proposes an action; the shield scores it and K - 1 alternatives (Gaussian
perturbations of it, and uniform random actions so that a policy heading straight into a
hazard still has a different way out; every action of a discrete space) with Q_c, the
discounted chance of entering a hazard soon. The policy's action is kept when it scores at
most ``delta``; otherwise the safe candidate closest to it is executed, and when no candidate
is safe, the safest. On a discrete space every other action is equally far from the
policy's, so "closest" is the policy's own ranking: where the policy offers
``action_preferences`` (a discrete actor's distribution; a planner's controller towards its
waypoint), the safe action it prefers most; an order-blind pick would send a planner that
keeps asking for the blocked move back and forth between two cells. The shield is a
pure filter: it changes an action only when that action is unsafe, so the policy keeps its
own route everywhere else. ``interventions`` counts the rows it changed, per call, so the
evaluator can report an intervention rate per episode.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.policies import policy_name
from qprl_offline.models.actions import ActionSpace


@dataclass(frozen=True)
class ShieldConfig:
    """How the shield searches for a safe action."""

    delta: float = 0.1
    """Largest Q_c an executed action may have (a discounted entry chance, in [0, 1])."""
    candidates: int = 32
    """K: the policy's action and K - 1 alternatives."""
    noise_std: float = 0.3
    """Std of the Gaussian perturbations (actions live in [-1, 1])."""
    random_fraction: float = 0.25
    """Share of the alternatives drawn uniformly from the action box instead."""
    seed: int = 0
    """Seed of the candidate generator (same seed, same evaluation)."""
    lookahead: int = 0
    """Steps of the braking lookahead (``evaluation/lookahead.py``) beside or instead of a
    learned Q_c: an action is unsafe when braking right after it still enters a hazard under
    a linear model of the logged dynamics. 0: no lookahead."""

    def __post_init__(self) -> None:
        if not 0.0 <= self.delta <= 1.0:
            raise QPRLError(f"--shield-delta must lie in [0, 1] (Q_c is a discounted entry "
                            f"chance), got {self.delta}.")
        if self.candidates < 1:
            raise QPRLError(f"--shield-candidates must be at least 1, got {self.candidates}.")
        if self.lookahead < 0:
            raise QPRLError(f"--shield-lookahead must be >= 0 steps, got {self.lookahead}.")
        if self.noise_std < 0 or not 0.0 <= self.random_fraction <= 1.0:
            raise QPRLError("shield noise_std must be >= 0 and random_fraction in [0, 1].")


def choose_safe(actions: np.ndarray, values: np.ndarray, delta: float,
                rank: np.ndarray | None = None) -> np.ndarray:
    """Per row, the index of the candidate to execute: 0 (the policy's own action) if its value
    is at most ``delta``, else the safe candidate ranked first, else the lowest value.

    ``actions`` (N, K, A) with the policy's action first, ``values`` (N, K); ``rank`` (N, K),
    lower first, defaults to the squared distance from the policy's action."""
    safe = values <= delta
    gap = np.square(actions - actions[:, :1]).sum(-1) if rank is None else rank
    nearest = np.where(safe, gap, np.inf).argmin(1)
    pick = np.where(safe.any(1), nearest, values.argmin(1))
    return np.where(safe[:, 0], 0, pick)


class ShieldedPolicy:
    """``policy`` filtered by ``critic`` (anything with ``constraint_values(obs, actions)``:
    a ``ConstraintCritic``, or a QPRL model trained with one)."""

    def __init__(self, policy: Any, critic: Any, config: ShieldConfig | None = None) -> None:
        if not callable(getattr(critic, "constraint_values", None)):
            raise QPRLError(
                f"{type(critic).__name__} has no constraint-cost critic to shield with. Train "
                "one with `qprl fit --config trainers/constraint-critic-<maze>.yaml` and pass "
                "its checkpoint as --shield-critic."
            )
        self.inner = policy
        self.critic = critic
        self.space: ActionSpace | None = getattr(policy, "action_space", None)
        self.config = config or ShieldConfig()
        self.rng = np.random.default_rng(self.config.seed)
        self.name = f"{policy_name(policy)} + {getattr(critic, 'check_name', 'Q_c')} shield"
        self.interventions = np.zeros(0, dtype=bool)
        """Rows of the last ``act`` call whose action the shield replaced."""
        self.stats = {"steps": 0, "interventions": 0, "no_safe_action": 0}

    def __getattr__(self, name: str) -> Any:
        # planner hooks, potentials and dims of the policy underneath
        if name == "inner":
            raise AttributeError(name)
        return getattr(self.inner, name)

    def candidates(self, actions: np.ndarray) -> np.ndarray:
        """(N, K, A): the policy's action, then perturbations and uniform random actions (or,
        for a discrete space, every action's one-hot vector)."""
        cfg = self.config
        n, dim = actions.shape
        if self.discrete:
            every = np.broadcast_to(np.eye(dim, dtype=actions.dtype), (n, dim, dim))
            return np.concatenate([actions[:, None], every], 1)
        others = cfg.candidates - 1
        n_random = int(round(others * cfg.random_fraction))
        noisy = actions[:, None] + cfg.noise_std * self.rng.standard_normal(
            (n, others - n_random, dim))
        uniform = self.rng.uniform(-1.0, 1.0, (n, n_random, dim))
        return np.clip(np.concatenate([actions[:, None], noisy, uniform], 1), -1.0, 1.0)

    def _with_backups(self, observation: np.ndarray, cand: np.ndarray) -> np.ndarray:
        """``cand`` plus the check's own backup actions (a braking lookahead's brake), if any:
        the action a model-based check verified a step ago is always among the choices."""
        backups = getattr(self.critic, "backup_actions", None)
        if self.discrete or not callable(backups):
            return cand
        extra = np.asarray(backups(observation), dtype=cand.dtype)
        return np.concatenate([cand, extra], 1) if extra.size else cand

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        proposed, rank = self._proposal(observation, desired_goal)
        cand = self._with_backups(observation, self.candidates(proposed))
        values = np.asarray(self.critic.constraint_values(observation, cand), dtype=np.float64)
        pick = choose_safe(cand, values, self.config.delta, rank)
        rows = np.arange(len(pick))
        self.interventions = pick != 0
        self.stats["steps"] += len(pick)
        self.stats["interventions"] += int(self.interventions.sum())
        self.stats["no_safe_action"] += int((values > self.config.delta).all(1).sum())
        chosen = cand[rows, pick]
        return self.space.to_env(chosen) if self.discrete and self.space else chosen

    def _proposal(self, observation: np.ndarray, desired_goal: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray | None]:
        """The policy's action vectors (N, A) and, on a discrete space whose policy ranks its
        actions, the rank of each candidate (N, 1 + n): the greedy action, then every action
        by descending preference."""
        n = len(observation)
        ranks = getattr(self.inner, "action_preferences", None) if self.discrete else None
        if callable(ranks) and not getattr(self.inner, "temperature", 0.0):  # greedy policies
            assert self.space is not None
            prefs = np.asarray(ranks(observation, desired_goal), dtype=np.float64).reshape(n, -1)
            proposed = np.eye(self.space.dim)[prefs.argmax(1)]
            return proposed, np.concatenate([np.full((n, 1), -np.inf), -prefs], 1)
        proposed = np.asarray(self.inner.act(observation, desired_goal))
        if self.discrete:
            assert self.space is not None
            proposed = self.space.encode(proposed.reshape(-1), "the shielded policy's actions")
        return proposed.astype(np.float64).reshape(n, -1), None

    @property
    def discrete(self) -> bool:
        return self.space is not None and self.space.discrete

    def summary(self) -> dict[str, float]:
        """Counts over every row this shield judged (per episode they are in the records;
        under a planner the rows of idle sub-envs are judged too)."""
        steps = max(self.stats["steps"], 1)
        return {"steps": float(self.stats["steps"]),
                "intervention_rate": self.stats["interventions"] / steps,
                "no_safe_rate": self.stats["no_safe_action"] / steps,
                "delta": self.config.delta, "candidates": float(self.config.candidates),
                "lookahead": float(self.config.lookahead)}
