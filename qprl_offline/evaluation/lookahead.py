"""A model-based hazard check for the shield: after this action, can the agent still stop?

The learned Q_c knows only the situations the logged data holds. A policy that drifts
towards a hazard slower than the noisy expert ever entered one is off its support
(PointMaze Medium: shielded entries at 1.8-2.6 m/s, logged ones at 4.4-5.3), and the critic
scores the entering action as safe. The dynamics are another matter: away from walls a
PointMaze step is linear, and least squares on the logged transitions, refitted without the
rows it explains worst (wall contacts, where the ball stops dead), finds it on Medium:
``dv = 0.238 a - 0.0024 v`` per step. One fit over every row is biased by the contacts
(``dv = 0.224 a - 0.0128 v``): it brakes 13% harder than the ball can at 4.6 m/s
(``scripts/fit_dynamics.py``), and a ball the shield lets keep its speed on that
promise enters the hazard on every episode of Medium's task1-up. ``BrakingLookahead`` rolls
each candidate action one step through that model, then brakes as hard as the action box
allows for the rest of the horizon, and asks the cost model's own hazard test (the one that
relabelled the data) whether that path enters a hazard. An action passes if braking right
after it keeps the agent out: the classic backup-controller safety check, with the backup
learned from the data and the constraint the user's own.

The model ignores walls, so a braking path that would stop at a wall can reach a hazard
behind it: the check errs towards blocking an action, never towards letting an entry pass
that the model foresees.

With a horizon of one step the check is the action's own predicted successor, which is what
a discrete space gets (one-hot actions into the same least-squares model): a grid move
carries no momentum, so a move is unsafe exactly when it lands in a hazard. On the
GridWorld data the model predicts all 1,510 logged hazard entries and no other step as one,
where a learned Q_c smears the hazard over its neighbours' moves (a 10,000-step critic blocks
0-4 safe moves at delta 0.5: ``scripts/grid_shield_errors.py``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from qprl_offline.data.goal_sampler import FlatTransitions
from qprl_offline.errors import QPRLError


@dataclass(frozen=True)
class LinearDynamics:
    """``next_obs = obs + [obs, action, 1] @ weights``, fitted to logged transitions."""

    weights: np.ndarray
    """(obs_dim + action_dim + 1, obs_dim)."""
    obs_dim: int
    position_dims: tuple[int, ...]
    """The observation dims that hold the position (the cost model's)."""

    @classmethod
    def fit(cls, transitions: FlatTransitions, position_dims: tuple[int, ...],
            max_rows: int = 200_000, seed: int = 0, keep: float = 0.8,
            passes: int = 3) -> LinearDynamics:
        """Least squares on (up to ``max_rows``, drawn with ``seed``) logged transitions, then
        ``passes`` refits on the ``keep`` share of rows the last fit explains best (residuals
        in units of each dim's spread of changes): the free-space dynamics, without the
        contacts that would bias them (``passes=0``: one fit over every row)."""
        rows = transitions.valid_indices
        if len(rows) > max_rows:
            rows = np.sort(np.random.default_rng(seed).choice(rows, max_rows, replace=False))
        obs = transitions.observations[rows].astype(np.float64)
        inputs = np.hstack([obs, transitions.actions[rows].astype(np.float64),
                            np.ones((len(rows), 1))])
        change = transitions.observations[rows + 1].astype(np.float64) - obs
        weights = np.linalg.lstsq(inputs, change, rcond=None)[0]
        scale = change.std(axis=0) + 1e-9
        for _ in range(passes):
            misfit = np.linalg.norm((change - inputs @ weights) / scale, axis=1)
            best = misfit <= np.quantile(misfit, keep)
            weights = np.linalg.lstsq(inputs[best], change[best], rcond=None)[0]
        return cls(weights, obs.shape[1], tuple(int(d) for d in position_dims))

    def step(self, obs: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Predicted next observations (..., obs_dim) for (..., obs_dim) and (..., action_dim)."""
        w_obs, w_act = self.weights[:self.obs_dim], self.weights[self.obs_dim:-1]
        return obs + obs @ w_obs + actions @ w_act + self.weights[-1]

    def brake(self, obs: np.ndarray) -> np.ndarray:
        """The action in [-1, 1] (per axis clipped) that leaves the least momentum: the
        smallest move of the position in the step after it, were no force applied then.
        For a point mass, hard braking."""
        w_obs, bias = self.weights[:self.obs_dim], self.weights[-1]
        pos = list(self.position_dims)
        coast = obs + obs @ w_obs + bias  # the next state without a force
        drift = coast @ w_obs[:, pos] + bias[pos]  # its next move, still without one
        return np.clip(-drift @ self._brake_gain, -1.0, 1.0)

    @cached_property
    def _brake_gain(self) -> np.ndarray:
        """pinv of how an action now moves the position a step later, (P, A)."""
        return np.linalg.pinv(self.weights[self.obs_dim:-1] @ self.weights[:self.obs_dim,
                                                                            list(self.position_dims)])


class BrakingLookahead:
    """``constraint_values(obs, actions)``: 0 where braking for ``horizon - 1`` steps after
    the action keeps the agent out of every hazard; where it does not, a value in (0.5, 1],
    the larger the sooner the entry (so that when no action is safe, the shield takes the
    one that enters last). A check the shield can use as it is, or beside a learned Q_c
    (``WorstOf``). ``backup_actions`` offers the shield the braking action itself, the one
    action the check has just verified a step ago."""

    def __init__(self, dynamics: LinearDynamics, hazard: Callable[[np.ndarray], np.ndarray],
                 horizon: int) -> None:
        if horizon < 1:
            raise QPRLError(f"--shield-lookahead must be at least 1 step, got {horizon}.")
        self.dynamics, self.hazard, self.horizon = dynamics, hazard, int(horizon)
        self.check_name = ("one-step lookahead" if self.horizon == 1
                           else f"{self.horizon}-step braking lookahead")

    def constraint_values(self, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
        acts = np.asarray(actions, dtype=np.float64)
        state = np.broadcast_to(np.asarray(observations, dtype=np.float64)[:, None],
                                (*acts.shape[:2], self.dynamics.obs_dim))
        inside = self.hazard(state)
        first_entry = np.full(acts.shape[:2], self.horizon)
        for t in range(self.horizon):
            state = self.dynamics.step(state, acts if t == 0 else self.dynamics.brake(state))
            now = self.hazard(state)
            first_entry = np.where(now & ~inside & (first_entry == self.horizon), t,
                                   first_entry)
            inside = now
        return np.where(first_entry < self.horizon, 1.0 - first_entry / (2 * self.horizon), 0.0)

    def backup_actions(self, observations: np.ndarray) -> np.ndarray:
        """(N, 1, A): brake now."""
        return self.dynamics.brake(np.asarray(observations, dtype=np.float64))[:, None]


class WorstOf:
    """Several constraint checks as one: an action's value is the largest of theirs, and the
    backup actions are all of theirs."""

    def __init__(self, *checks: object) -> None:
        self.checks = checks
        self.check_name = " + ".join(getattr(c, "check_name", "Q_c") for c in checks)

    def constraint_values(self, observations: np.ndarray, actions: np.ndarray) -> np.ndarray:
        return np.max([np.asarray(c.constraint_values(observations, actions),  # type: ignore[attr-defined]
                                  dtype=np.float64) for c in self.checks], axis=0)

    def backup_actions(self, observations: np.ndarray) -> np.ndarray:
        parts = [c.backup_actions(observations) for c in self.checks  # type: ignore[attr-defined]
                 if callable(getattr(c, "backup_actions", None))]
        n = len(observations)
        return np.concatenate(parts, 1) if parts else np.zeros((n, 0, 0))
