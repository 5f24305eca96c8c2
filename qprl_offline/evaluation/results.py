"""What one evaluation measured: episode records, their summaries, reference scores and the
whole result (``report.result_to_dict`` fixes its JSON form)."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from qprl_offline.families.base import Protocol
from qprl_offline.metrics import nanmean, normalized_score


@dataclass
class EpisodeRecord:
    """One evaluation episode, as measured online."""

    task: str
    """Task name (``random-NNN`` in the random-goals mode)."""
    mode: str
    """'task' (fixed protocol task) or 'random' (random-goals mode)."""
    episode: int
    """Index of the episode within its task."""
    seed: int
    """Reset seed (fixes the env's start/goal position noise)."""
    start_cell: tuple[Any, ...]
    """The task's start as the protocol gives it (a maze cell, a table position, ...)."""
    goal_cell: tuple[Any, ...]
    """The task's goal as the protocol gives it."""
    start_xy: tuple[float, ...]
    """Actual start after the env's noise: the first (up to two) achieved-goal values."""
    goal_xy: tuple[float, ...]
    """Actual goal after the env's noise: the first (up to two) desired-goal values."""
    success: bool
    """Came within the protocol's success radius of the goal."""
    length: int
    """Steps taken (up to and including the success step)."""
    cost: float
    """Summed traversal cost, as the CostWrapper charged it."""
    ret: float
    """Return: -cost + success_bonus * success."""
    optimal_cost: float
    """Oracle C* from the actual start to within the success radius of the actual goal."""
    hazard_entries: int
    """Steps that entered a hazard (constraint violations)."""
    lyapunov_breaks: int = 0
    """Steps with Phi(s') > Phi(s) + eps (0 when the policy has no potential)."""
    lyapunov_checks: int = 0
    """Steps on which the Lyapunov condition was checked."""
    shield_interventions: int = 0
    """Steps on which a run-time shield replaced the policy's action."""
    shield_checks: int = 0
    """Steps a run-time shield looked at (0: no shield)."""
    trajectory: np.ndarray | None = field(default=None, repr=False)
    """(length + 1, 2) positions, kept for figures (not written to JSON)."""

    @property
    def efficiency(self) -> float:
        """cost / C* on a success (1.0 is the limit); NaN on a failure."""
        if not self.success or not math.isfinite(self.optimal_cost) or self.optimal_cost <= 0:
            return math.nan
        return self.cost / self.optimal_cost


METRIC_KEYS = (
    "episodes",
    "success_rate",
    "cost",
    "cost_success",
    "optimal_cost",
    "cost_efficiency",
    "hazard_entries",
    "hazard_episode_share",
    "lyapunov_break_rate",
    "shield_intervention_rate",
    "episode_length",
    "return",
    "normalized_return",
)
"""Metrics reported per task, per mode and overall (the JSON schema lists the same)."""


def summarize_episodes(
    episodes: Sequence[EpisodeRecord], reference: tuple[float, float] | None = None
) -> dict[str, float]:
    """Mean metrics over episodes; ``reference`` = (random return, expert return)."""
    eps = list(episodes)
    if not eps:
        return {k: (0 if k == "episodes" else math.nan) for k in METRIC_KEYS}
    success = np.array([e.success for e in eps], dtype=float)
    checks = sum(e.lyapunov_checks for e in eps)
    shield_checks = sum(e.shield_checks for e in eps)
    ret = float(np.mean([e.ret for e in eps]))
    out = {
        "episodes": len(eps),
        "success_rate": float(success.mean()),
        "cost": float(np.mean([e.cost for e in eps])),
        "cost_success": nanmean([e.cost if e.success else math.nan for e in eps]),
        "optimal_cost": float(np.mean([e.optimal_cost for e in eps])),
        "cost_efficiency": nanmean([e.efficiency for e in eps]),
        "hazard_entries": float(np.mean([e.hazard_entries for e in eps])),
        "hazard_episode_share": float(np.mean([e.hazard_entries > 0 for e in eps])),
        "lyapunov_break_rate": (
            sum(e.lyapunov_breaks for e in eps) / checks if checks else math.nan
        ),
        "shield_intervention_rate": (
            sum(e.shield_interventions for e in eps) / shield_checks if shield_checks
            else math.nan
        ),
        "episode_length": float(np.mean([e.length for e in eps])),
        "return": ret,
        "normalized_return": (
            normalized_score(ret, reference[0], reference[1]) if reference else math.nan
        ),
    }
    return out


@dataclass
class ReferenceScores:
    """Mean returns of the random and expert policies under one protocol, per task name.

    Keys are task names plus 'tasks' (all fixed tasks) and 'random' (random-goals mode).
    """

    random: dict[str, float]
    expert: dict[str, float]
    expert_success: dict[str, float]
    random_success: dict[str, float]

    def pair(self, key: str) -> tuple[float, float] | None:
        if key in self.random and key in self.expert:
            return self.random[key], self.expert[key]
        return None

    def to_dict(self) -> dict[str, dict[str, float]]:
        return {
            "random_return": dict(self.random),
            "expert_return": dict(self.expert),
            "random_success": dict(self.random_success),
            "expert_success": dict(self.expert_success),
        }


@dataclass
class EvalResult:
    """Everything one evaluation measured; ``report.result_to_dict`` fixes its JSON form."""

    protocol: Protocol
    policy_name: str
    cost_model: dict[str, Any]
    """The cost model's ``describe()``."""
    episodes: list[EpisodeRecord]
    shield: bool = False
    reference: ReferenceScores | None = None
    diagnostics: dict[str, float] = field(default_factory=dict)
    """Model diagnostics: rank correlations of d with C*, of Phi with the true potential; for
    a planner, what its routes cost under the oracle against C* (``route_cost_ratio``)."""
    timing: dict[str, float] = field(default_factory=dict)
    checkpoint: str | None = None
    dataset_id: str | None = None
    env_id: str | None = None
    """The env actually run (the dataset's; the protocol's when evaluating without one)."""

    def task_names(self) -> list[str]:
        return [t.name for t in self.protocol.tasks]

    def by_task(self) -> dict[str, dict[str, float]]:
        out = {}
        for name in self.task_names():
            eps = [e for e in self.episodes if e.mode == "task" and e.task == name]
            ref = self.reference.pair(name) if self.reference else None
            out[name] = summarize_episodes(eps, ref)
        return out

    def overall(self) -> dict[str, float]:
        """All fixed-task episodes together."""
        eps = [e for e in self.episodes if e.mode == "task"]
        return summarize_episodes(eps, self.reference.pair("tasks") if self.reference else None)

    def random_goals(self) -> dict[str, float] | None:
        eps = [e for e in self.episodes if e.mode == "random"]
        if not eps:
            return None
        return summarize_episodes(eps, self.reference.pair("random") if self.reference else None)

    def headline(self) -> dict[str, float]:
        """The numbers a callback logs: overall when there are fixed tasks, else random."""
        return self.overall() if self.protocol.tasks else (self.random_goals() or {})
