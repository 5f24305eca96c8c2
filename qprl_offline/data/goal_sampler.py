"""Flat transition arrays and OGBench-style goal relabelling, in numpy only.

The whole dataset lives in a few contiguous arrays indexed by a *state index*: episode `e` with
`T_e` transitions occupies `T_e + 1` consecutive rows (its final state included), so the
successor of transition `i` is row `i + 1` and every per-batch quantity is index arithmetic:
no per-sample Python loops and no copies of the dataset per batch.

Goals for a transition `s = i` are drawn from a mixture:

- *current*: the goal is `s` itself;
- *future*: a state `i + k` of the same episode, `k ~ Geometric(1 - gamma)` (so `k >= 1` and
  `E[k] = 1 / (1 - gamma)`), clipped to the episode's final state;
- *random*: a uniformly random state of the dataset.

For each goal the sampler also returns the observed cost of the logged trajectory from `s` to
the goal, `cum[goal] - cum[s]` with `cum` the prefix sums of the step costs. Where the goal lies
later in `s`'s own trajectory this is an upper bound on the optimal cost (the QPRL trajectory
term); elsewhere it is 0 and `goal_in_trajectory` is False.

Actors may train on goals of their own (``actor_goals``): OGBench's actors take future goals
only, uniform over the rest of the trajectory, so that behaviour cloning always clones an action
that was heading for its goal, while the critic keeps the mixture above.

A *trajectory* is an episode, or, with chaining (``FlatTransitions.chain``), a run of
consecutive episodes each of which starts exactly where the previous one ended (PointMaze's
goal segments, D4RL's cut trajectories): future goals may then lie several segments ahead.
The duplicated boundary state costs nothing, so trajectory costs stay exact.

Randomness comes only from the `np.random.Generator` passed in, so the same generator state gives
the same batch.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from qprl_offline.errors import QPRLError

CURRENT, FUTURE, RANDOM = 0, 1, 2
"""Goal type codes in `GoalIndices.goal_types`."""
ACTOR_GOALS = ("same", "future_uniform", "future_geometric")
"""Actor goal modes: the critic's goals, or future goals only (uniform or geometric offset)."""

_P_TOLERANCE = 1e-6  # how far p_current + p_future + p_random may be from 1 (float round-off)


@dataclasses.dataclass(frozen=True)
class GoalSamplingConfig:
    """How goals are relabelled. The defaults are OGBench's value-goal mixture for its HER-style
    learners (GCIVL/GCIQL): mostly trajectory goals, which carry an observed cost, some random
    goals so that far-apart pairs are seen, and some current goals (d(s, s) = 0, success)."""

    p_current: float = 0.2
    """Probability that the goal is the current state s."""
    p_future: float = 0.5
    """Probability that the goal is a later state of s's own episode (geometric offset)."""
    p_random: float = 0.3
    """Probability that the goal is a uniformly random dataset state."""
    gamma: float = 0.99
    """Discount of the geometric future offset: k ~ Geometric(1 - gamma), mean 1 / (1 - gamma)."""
    actor_goals: str = "same"
    """Goals the actor trains on: 'same' (the mixture above), 'future_uniform' (a later state of
    the trajectory, uniform over the rest of it: OGBench's actor goals) or 'future_geometric'
    (the geometric offset above, future goals only)."""
    hazard_oversample: float = 1.0
    """Weight of the transitions in the ``hazard_window`` steps up to and including a hazard
    entry when drawing a batch's transitions (1: uniform). Hazard entries are rare (53 of
    38,267 steps in the Medium data), so a constraint-cost critic needs them oversampled."""
    hazard_window: int = 10
    """Steps before an entry that count as leading up to it."""

    def __post_init__(self) -> None:
        if not (self.hazard_oversample >= 1.0 and self.hazard_window >= 1):
            raise QPRLError(f"Goal sampling: hazard_oversample={self.hazard_oversample} must be "
                            f">= 1 and hazard_window={self.hazard_window} >= 1.")
        if self.actor_goals not in ACTOR_GOALS:
            raise QPRLError(f"Goal sampling: actor_goals={self.actor_goals!r} must be one of "
                            f"{list(ACTOR_GOALS)}.")
        probs = {"p_current": self.p_current, "p_future": self.p_future, "p_random": self.p_random}
        for name, p in probs.items():
            if not (0.0 <= float(p) <= 1.0):
                raise QPRLError(
                    f"Goal sampling: {name}={p} is a probability; use a value in [0, 1]."
                )
        total = sum(float(p) for p in probs.values())
        if abs(total - 1.0) > _P_TOLERANCE:
            raise QPRLError(
                f"Goal sampling probabilities must sum to 1: p_current={self.p_current} + "
                f"p_future={self.p_future} + p_random={self.p_random} = {total:g}. Change them "
                "so they add up to 1 (the defaults are 0.2, 0.5 and 0.3)."
            )
        if not (0.0 <= float(self.gamma) < 1.0):
            raise QPRLError(
                f"Goal sampling: gamma={self.gamma} must lie in [0, 1) (0.99 gives future goals "
                "about 100 steps ahead on average)."
            )


class FlatTransitions:
    """A whole dataset as contiguous arrays indexed by state index.

    Rows of episode `e` are `start_e .. end_e` (inclusive), `end_e - start_e` transitions. At the
    final row of an episode there is no action: `actions` and `costs` hold zeros there, and that
    index is not in `valid_indices` (it is a state, and can be a goal, but not a transition).

    Attributes:
        observations: (N, obs_dim) float32, every state including each episode's final state.
        actions: (N, act_dim) float32, action taken at each state (zeros at final states).
        costs: (N,) float32, cost of the transition starting at each state (0 at final states).
        achieved_goals: (N, goal_dim) float32 goal-space value of each state, or None.
        episode_index: (N,) int64, ordinal episode number (0..E-1) of each state.
        episode_start: (N,) int64, state index of the first state of that episode.
        episode_end: (N,) int64, state index of the final state of that episode.
        valid_indices: (M,) int64, state indices where a transition starts (M = sum T_e).
        episode_ids: (E,) int64, the source dataset's id of each episode (for messages).
        hazard_entries: (N,) bool, whether the transition starting at each state entered a
            hazard (a constraint violation); False at final states and without hazard data.
        cum_costs: (N + 1,) float64 prefix sums: cum_costs[j] = sum(costs[:j]).
    """

    def __init__(
        self,
        observations: np.ndarray,
        actions: np.ndarray,
        costs: np.ndarray,
        episode_lengths: Sequence[int] | np.ndarray,
        achieved_goals: np.ndarray | None = None,
        episode_ids: Sequence[int] | np.ndarray | None = None,
        hazard_entries: np.ndarray | None = None,
    ) -> None:
        lengths = np.asarray(episode_lengths, dtype=np.int64)
        if lengths.ndim != 1 or lengths.size == 0 or (lengths < 0).any():
            raise ValueError("FlatTransitions: episode_lengths must be a non-empty 1-d array >= 0.")
        num_states = int(lengths.sum() + lengths.size)
        self.observations = _as_rows(observations, num_states, "observations")
        self.actions = _as_rows(actions, num_states, "actions")
        self.costs = np.ascontiguousarray(costs, dtype=np.float32)
        if self.costs.shape != (num_states,):
            raise ValueError(
                f"FlatTransitions: costs must have shape ({num_states},), got {self.costs.shape}."
            )
        self.achieved_goals = (
            None
            if achieved_goals is None
            else _as_rows(achieved_goals, num_states, "achieved_goals")
        )

        starts = np.concatenate([[0], np.cumsum(lengths + 1)[:-1]]).astype(np.int64)
        ends = starts + lengths
        self.episode_index = np.repeat(np.arange(lengths.size, dtype=np.int64), lengths + 1)
        self.episode_start = starts[self.episode_index]
        self.episode_end = ends[self.episode_index]
        is_final = np.zeros(num_states, dtype=bool)
        is_final[ends] = True
        self.valid_indices = np.flatnonzero(~is_final).astype(np.int64)
        if self.valid_indices.size == 0:
            raise ValueError("FlatTransitions: the dataset holds no transitions.")
        # Final rows carry no transition: their padding must be zero so prefix sums stay exact
        # (copy first rather than write into the caller's arrays).
        if self.actions[is_final].any():
            self.actions = self.actions.copy()
            self.actions[is_final] = 0.0
        if self.costs[is_final].any():
            self.costs = self.costs.copy()
            self.costs[is_final] = 0.0
        self.episode_lengths = lengths
        self.episode_ids = (
            np.arange(lengths.size, dtype=np.int64)
            if episode_ids is None
            else np.asarray(episode_ids, dtype=np.int64)
        )
        if self.episode_ids.shape != lengths.shape:
            raise ValueError("FlatTransitions: episode_ids must have one entry per episode.")
        self.cum_costs = np.concatenate([[0.0], np.cumsum(self.costs, dtype=np.float64)])
        self.hazard_entries = (np.zeros(num_states, dtype=bool) if hazard_entries is None
                               else np.asarray(hazard_entries, dtype=bool))
        if self.hazard_entries.shape != (num_states,):
            raise ValueError(f"FlatTransitions: hazard_entries must have shape ({num_states},).")
        self.hazard_entries = self.hazard_entries & ~is_final
        self.trajectory_index = self.episode_index
        self.trajectory_end = self.episode_end
        self.num_chained = 0

    def chain(self) -> int:
        """Join consecutive episodes into one trajectory wherever an episode starts exactly at
        the state the previous one ended in (same observation, to the bit); returns how many
        boundaries were joined. Episodes that do not meet this way (another run, another
        worker, a held-out episode between them) stay apart, so no goal crosses a gap."""
        lengths = self.episode_lengths
        starts = np.concatenate([[0], np.cumsum(lengths + 1)[:-1]]).astype(np.int64)
        ends = starts + lengths
        joins = np.all(self.observations[ends[:-1]] == self.observations[starts[1:]], axis=1)
        chain_of_episode = np.concatenate([[0], np.cumsum(~joins)]).astype(np.int64)
        last_episode = np.flatnonzero(np.concatenate([~joins, [True]]))
        self.trajectory_index = chain_of_episode[self.episode_index]
        self.trajectory_end = ends[last_episode][self.trajectory_index]
        self.num_chained = int(joins.sum())
        return self.num_chained

    @property
    def num_trajectories(self) -> int:
        return self.num_episodes - self.num_chained

    @classmethod
    def from_episodes(
        cls,
        observations: Sequence[np.ndarray],
        actions: Sequence[np.ndarray],
        costs: Sequence[np.ndarray],
        achieved_goals: Sequence[np.ndarray] | None = None,
        episode_ids: Sequence[int] | None = None,
        hazard_entries: Sequence[np.ndarray] | None = None,
    ) -> FlatTransitions:
        """Concatenate per-episode arrays: observations (T+1, D), actions (T, A), costs (T,),
        hazard entries (T,)."""
        if not (len(observations) == len(actions) == len(costs)) or not observations:
            raise ValueError("FlatTransitions.from_episodes: need equally many (>0) episodes.")
        lengths = []
        act_rows, cost_rows = [], []
        act_dim = next((int(np.prod(np.shape(a)[1:])) for a in actions if len(a)), 1)
        for e, (o, a, c) in enumerate(zip(observations, actions, costs, strict=True)):
            t = len(a)
            if len(o) != t + 1 or len(c) != t:
                raise ValueError(
                    f"FlatTransitions.from_episodes: episode {e} has {len(o)} observations, "
                    f"{t} actions and {len(c)} costs; expected T+1, T and T."
                )
            lengths.append(t)
            a2 = np.asarray(a, dtype=np.float32).reshape(t, act_dim)
            act_rows.append(a2)
            act_rows.append(np.zeros((1, a2.shape[1]), dtype=np.float32))
            cost_rows.append(np.asarray(c, dtype=np.float32).reshape(t))
            cost_rows.append(np.zeros(1, dtype=np.float32))
        obs = np.concatenate(
            [np.asarray(o, dtype=np.float32).reshape(len(o), -1) for o in observations]
        )
        goals = (
            None
            if achieved_goals is None
            else np.concatenate(
                [np.asarray(g, dtype=np.float32).reshape(len(g), -1) for g in achieved_goals]
            )
        )
        entries = None
        if hazard_entries is not None:
            entries = np.concatenate([np.append(np.asarray(h, dtype=bool).reshape(-1), False)
                                      for h in hazard_entries])
        return cls(
            obs,
            np.concatenate(act_rows),
            np.concatenate(cost_rows),
            lengths,
            achieved_goals=goals,
            episode_ids=episode_ids,
            hazard_entries=entries,
        )

    @property
    def num_states(self) -> int:
        return int(self.observations.shape[0])

    @property
    def num_transitions(self) -> int:
        return int(self.valid_indices.size)

    @property
    def num_episodes(self) -> int:
        return int(self.episode_lengths.size)

    @property
    def obs_dim(self) -> int:
        return int(self.observations.shape[1])

    @property
    def action_dim(self) -> int:
        return int(self.actions.shape[1])

    def __repr__(self) -> str:
        return (
            f"FlatTransitions(episodes={self.num_episodes}, transitions={self.num_transitions}, "
            f"states={self.num_states}, obs_dim={self.obs_dim}, action_dim={self.action_dim})"
        )


def _as_rows(array: np.ndarray, num_rows: int, name: str) -> np.ndarray:
    out = np.ascontiguousarray(array, dtype=np.float32)
    if out.ndim != 2 or out.shape[0] != num_rows:
        raise ValueError(
            f"FlatTransitions: {name} must have shape ({num_rows}, dim), got {out.shape}."
        )
    return out


def lift_goals(goals: np.ndarray, template: np.ndarray, goal_dims: np.ndarray) -> np.ndarray:
    """Goal-space values (..., G) -> goal states (..., D): `template` with `goal_dims` replaced."""
    goals = np.asarray(goals, dtype=np.float32)
    if goals.shape[-1:] != (len(goal_dims),):
        raise ValueError(
            f"lift_goals: goals have trailing dim {goals.shape[-1:]}, expected {len(goal_dims)} "
            f"(goal_dims={list(map(int, goal_dims))})."
        )
    out = np.empty(goals.shape[:-1] + template.shape, dtype=np.float32)
    out[...] = template
    out[..., goal_dims] = goals
    return out


@dataclasses.dataclass(frozen=True)
class GoalIndices:
    """The index draw behind one batch, kept apart from the gather so tests can inspect it."""

    indices: np.ndarray
    """(B,) state index s of each transition (s + 1 is its successor)."""
    goal_indices: np.ndarray
    """(B,) state index of each goal."""
    goal_types: np.ndarray
    """(B,) int8: CURRENT, FUTURE or RANDOM."""
    random_indices: np.ndarray
    """(B,) state index of each global-push random goal."""
    actor_goal_indices: np.ndarray | None = None
    """(B,) state index of each actor goal, or None when the actor takes the critic's goals."""


class GoalSampler:
    """Draws whole batches of (s, a, s', c, goal, trajectory cost) by vectorised index arithmetic.

    Goals are returned as goal *states*: with `goal_dims` given, a goal is `goal_template` with the
    goal dims replaced by the goal state's achieved goal (the same lifting evaluation applies to a
    desired goal); without `goal_dims`, the full goal observation.
    """

    def __init__(
        self,
        transitions: FlatTransitions,
        config: GoalSamplingConfig | None = None,
        goal_dims: Sequence[int] | np.ndarray | None = None,
        goal_template: np.ndarray | None = None,
    ) -> None:
        self.transitions = transitions
        self.config = config if config is not None else GoalSamplingConfig()
        t = transitions
        if goal_dims is None:
            self.goal_dims = None
            self._goal_values = t.observations
            self._template = None
        else:
            self.goal_dims = np.asarray(goal_dims, dtype=np.int64)
            if (
                self.goal_dims.ndim != 1
                or (self.goal_dims < 0).any()
                or (self.goal_dims >= t.obs_dim).any()
            ):
                raise ValueError(
                    f"GoalSampler: goal_dims {goal_dims} must index observation dims "
                    f"0..{t.obs_dim - 1}."
                )
            self._template = (
                t.observations.mean(axis=0)
                if goal_template is None
                else np.asarray(goal_template, dtype=np.float32)
            ).astype(np.float32)
            if self._template.shape != (t.obs_dim,):
                raise ValueError(
                    f"GoalSampler: goal_template must have shape ({t.obs_dim},), "
                    f"got {self._template.shape}."
                )
            values = (
                t.achieved_goals
                if t.achieved_goals is not None
                else t.observations[:, self.goal_dims]
            )
            if values.shape[1] != self.goal_dims.size:
                raise ValueError(
                    f"GoalSampler: achieved goals have {values.shape[1]} dims but goal_dims has "
                    f"{self.goal_dims.size}."
                )
            self._goal_values = np.ascontiguousarray(values, dtype=np.float32)
        c = self.config
        # Thresholds on one uniform draw u: current if u < t1, future if u < t2, else random.
        # t2 = 1 - p_random exactly, so p_random = 0 can never yield a random goal.
        self._t1 = float(c.p_current)
        self._t2 = 1.0 - float(c.p_random)
        self.near_hazard = self._near_hazard(c.hazard_window)
        weights = np.where(self.near_hazard[t.valid_indices], float(c.hazard_oversample), 1.0)
        self._cum_weights = None if (weights == 1.0).all() else np.cumsum(weights)

    def _near_hazard(self, window: int) -> np.ndarray:
        """(N,) bool: transitions in the ``window`` steps up to and including an entry."""
        t = self.transitions
        near = np.zeros(t.num_states, dtype=bool)
        entries = np.flatnonzero(t.hazard_entries)
        for back in range(window):
            rows = entries - back
            near[rows[rows >= t.episode_start[entries]]] = True
        return near

    def sample_indices(self, batch_size: int, rng: np.random.Generator) -> GoalIndices:
        """Draw transition, goal and random-goal indices for one batch."""
        if batch_size <= 0:
            raise ValueError(f"GoalSampler: batch_size must be positive, got {batch_size}.")
        t = self.transitions
        if self._cum_weights is None:
            pick = rng.integers(0, t.valid_indices.size, size=batch_size)
        else:  # transitions near a hazard entry weighted up
            pick = np.searchsorted(self._cum_weights, rng.random(batch_size)
                                   * self._cum_weights[-1], side="right")
        idx = t.valid_indices[pick]
        u = rng.random(batch_size)
        goal_types = (u >= self._t1).astype(np.int8) + (u >= self._t2).astype(np.int8)
        offsets = rng.geometric(1.0 - self.config.gamma, size=batch_size)
        end = t.trajectory_end[idx]
        future = np.minimum(idx + offsets, end)
        uniform = rng.integers(0, t.num_states, size=batch_size)
        goal_idx = np.where(
            goal_types == CURRENT, idx, np.where(goal_types == FUTURE, future, uniform)
        )
        random_idx = rng.integers(0, t.num_states, size=batch_size)
        actor_idx = None
        if self.config.actor_goals == "future_uniform":  # idx < end: one of idx + 1 .. end
            actor_idx = idx + 1 + (rng.random(batch_size) * (end - idx)).astype(np.int64)
        elif self.config.actor_goals == "future_geometric":
            actor_idx = np.minimum(idx + rng.geometric(1.0 - self.config.gamma, batch_size), end)
        return GoalIndices(idx, goal_idx, goal_types, random_idx, actor_idx)

    def gather(self, draw: GoalIndices) -> dict[str, np.ndarray]:
        """Turn an index draw into the arrays of a `GoalBatch` (float32, bool mask)."""
        t = self.transitions
        idx, goal_idx = draw.indices, draw.goal_indices
        in_traj = (t.trajectory_index[goal_idx] == t.trajectory_index[idx]) & (goal_idx >= idx)
        goal_costs = np.where(in_traj, t.cum_costs[goal_idx] - t.cum_costs[idx], 0.0)
        out = {
            "observations": t.observations[idx],
            "actions": t.actions[idx],
            "next_observations": t.observations[idx + 1],
            "costs": t.costs[idx],
            "goals": self.goal_states(goal_idx),
            "goal_costs": goal_costs.astype(np.float32),
            "goal_in_trajectory": in_traj,
            "random_goals": self.goal_states(draw.random_indices),
            "hazard_entries": t.hazard_entries[idx],
        }
        if draw.actor_goal_indices is not None:
            out["actor_goals"] = self.goal_states(draw.actor_goal_indices)
        return out

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        """One batch as a dict of numpy arrays (keys = `GoalBatch` fields)."""
        return self.gather(self.sample_indices(batch_size, rng))

    def random_goals(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """(B, obs_dim) uniformly random dataset states, lifted: goals for the global push."""
        return self.goal_states(rng.integers(0, self.transitions.num_states, size=batch_size))

    def goal_states(self, state_indices: np.ndarray) -> np.ndarray:
        """The goal state (lifted if goal_dims is set) of each given state index."""
        if self.goal_dims is None:
            return self._goal_values[state_indices]
        assert self._template is not None
        out = np.empty((len(state_indices), self._template.size), dtype=np.float32)
        out[:] = self._template
        out[:, self.goal_dims] = self._goal_values[state_indices]
        return out
