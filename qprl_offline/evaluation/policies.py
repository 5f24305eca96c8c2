"""The policies evaluation runs: the goal-policy protocol, a random floor, and the numpy view
of a learned model (``ModelPolicy``), with or without its run-time shield."""

from __future__ import annotations

import inspect
from collections.abc import Callable, Mapping
from typing import Any, runtime_checkable
from typing import Protocol as TypingProtocol

import numpy as np

from qprl_offline.data.goal_sampler import lift_goals
from qprl_offline.errors import QPRLError
from qprl_offline.models.actions import ActionSpace


@runtime_checkable
class GoalPolicy(TypingProtocol):
    """The goal policy protocol shared by scripted experts and learned models."""

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray: ...


class RandomPolicy:
    """Uniform random actions (in [-1, 1]^dim, or uniform over a discrete space's actions): the
    D4RL-style floor of the normalised return. An int ``action_space`` is a box of that size."""

    def __init__(self, action_space: ActionSpace | int = 2, seed: int = 0) -> None:
        self.space = (action_space if isinstance(action_space, ActionSpace)
                      else ActionSpace("box", int(action_space)))
        self.action_dim = self.space.dim
        self.rng = np.random.default_rng(seed)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return self.space.sample_env(self.rng, len(observation))


class ModelPolicy:
    """Numpy view of a learned model (QPRL and the other learners) for the evaluator.

    Goals are lifted from the model's spec exactly as in training. ``potential`` and
    ``distance`` exist only where the model exposes ``potential_of`` / ``distance``; they
    are in cost units, and so is ``lyapunov_eps``.
    """

    def __init__(self, model: Any, shield: bool = False) -> None:
        spec = getattr(model, "spec", None)
        if not isinstance(spec, Mapping):
            raise QPRLError(
                f"{type(model).__name__} has no data spec; build learners with "
                "from_datamodule(dm) or load them from a qprl-offline checkpoint."
            )
        self.model = model
        self.shield = bool(shield)
        self.obs_dim = int(spec["obs_dim"])
        self.action_dim = int(spec["action_dim"])
        self.action_space = ActionSpace.from_spec(spec)
        self.goal_dim = int(spec["goal_dim"])
        self.goal_dims = np.asarray(spec["goal_dims"], dtype=np.int64)
        self.goal_template = np.asarray(spec["goal_template"], dtype=np.float64)
        self.name = type(model).__name__ + (" + shield" if shield else "")
        self.temperature = float(getattr(model, "_sampling", (0.0, 0))[0])
        """Discrete actions: 0 acts greedily, > 0 samples the actor at this temperature."""
        if self.temperature:
            self.name += f" (sampled at T={self.temperature:g})"
        self._takes_shield = _accepts_shield(model)
        if shield and not self._takes_shield:
            raise QPRLError(
                f"--shield asks for the run-time shield, but {type(model).__name__} has none "
                "(its act() takes no shield argument). Evaluate without --shield."
            )
        scale = float(getattr(model, "cost_scale", 1.0))
        actor_cfg = getattr(getattr(model, "config", None), "actor", None)
        eps = getattr(actor_cfg, "lyapunov_epsilon", None)
        self.lyapunov_eps: float | None = None if eps is None else float(eps) / scale
        pot = getattr(model, "potential_of", None)
        self.potential: Callable[[np.ndarray], np.ndarray] | None = (
            (lambda obs: np.asarray(pot(obs), dtype=np.float64).reshape(-1))
            if callable(pot) else None
        )
        dist = getattr(model, "distance", None)
        self.distance: Callable[[np.ndarray, np.ndarray], np.ndarray] | None = (
            (lambda obs, goal: np.asarray(dist(obs, self.lift_goals(goal))).reshape(-1))
            if callable(dist) else None
        )

    def lift_goals(self, desired_goal: np.ndarray) -> np.ndarray:
        """Goal values -> goal states, exactly as the data module lifts training goals."""
        return lift_goals(desired_goal, self.goal_template, self.goal_dims)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        if self._takes_shield:  # explicit, so a model whose config enables it by default
            return self.model.act(observation, desired_goal, shield=self.shield)  # obeys us
        return self.model.act(observation, desired_goal)

    def action_preferences(self, observation: np.ndarray, desired_goal: np.ndarray
                           ) -> np.ndarray:
        """A discrete actor's distribution over its actions (the model's own)."""
        return self.model.action_preferences(observation, desired_goal)


def _accepts_shield(policy: Any) -> bool:
    try:
        return "shield" in inspect.signature(policy.act).parameters
    except (TypeError, ValueError, AttributeError):
        return False


def as_eval_policy(policy: Any, shield: bool = False) -> Any:
    """Learned models (anything with a data ``spec`` and ``act``) get a ModelPolicy; plain
    goal policies (scripted experts, probes) are used as they are."""
    if isinstance(policy, ModelPolicy):
        return policy if policy.shield == shield else ModelPolicy(policy.model, shield)
    if isinstance(getattr(policy, "spec", None), Mapping) and hasattr(policy, "act"):
        return ModelPolicy(policy, shield)
    if not callable(getattr(policy, "act", None)):
        raise QPRLError(
            f"{type(policy).__name__} is not a goal policy: it needs "
            "act(observation (N, obs_dim), desired_goal (N, goal_dim)) -> actions (N, act_dim)."
        )
    if shield:
        if not _accepts_shield(policy):
            raise QPRLError(
                f"--shield asks for the run-time shield, but the policy {policy_name(policy)} "
                "has none (its act() takes no shield argument). Evaluate without --shield."
            )
        return _Shielded(policy)
    return policy


class _Shielded:
    """A plain policy whose act() takes shield=True, called that way."""

    def __init__(self, policy: Any) -> None:
        self.inner = policy
        self.name = policy_name(policy) + " + shield"

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return self.inner.act(observation, desired_goal, shield=True)


def policy_name(policy: Any) -> str:
    """A policy's display name (its ``name``, else its class name)."""
    return str(getattr(policy, "name", None) or type(policy).__name__)
