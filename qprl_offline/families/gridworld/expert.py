"""The scripted GridWorld expert: the oracle's optimal policy with epsilon-random actions.

D4RL collected its mazes with a planner that knew the maze but not the reward, plus action
noise. The GridWorld expert does the same: at each step it takes the action of an optimal
path to its goal under the planning cost model (``GridOracle.greedy_actions``), and with
probability ``epsilon`` a uniformly random one of the four instead.

Which cost it plans under:

- **collection** (``collect.py``): unit cost, i.e. shortest paths in moves (breadth-first
  search), knowing nothing of terrain or hazards. One raw dataset is relabelled with three
  cost models (asymmetric, its steep variant, the symmetric twin); a behaviour policy tied to
  none of them is equally fair to all three, as D4RL's and this project's PointMaze expert
  are, and the gap between its routes and the cheapest ones is what value learning has to
  close (behaviour cloning cannot). On the shipped map its noise-free route is the cheapest
  one for 94% of the cell pairs under each of the three models; the rest step into a hazard
  the cheapest route goes round (without hazards: all but 0.01%). Terrain alone rarely
  changes the route here: under the 2 / 0.5 costs a route costs its moves plus half its
  down-moves plus the net climb, so a longer route is cheaper only if it saves more than
  twice its extra moves in down-moves.
- **evaluation** (``GridScenario.expert``): the evaluation's own cost model, so the
  noise-free expert is optimal: it reaches every goal at cost / C* = 1 exactly, the reference
  of normalised returns.

Actions come back as integer indices (N,), what a ``Discrete(4)`` env steps on.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from qprl_offline.errors import QPRLError
from qprl_offline.families.gridworld.oracle import GridOracle


@dataclass(frozen=True)
class GridExpertConfig:
    """Settings of the scripted expert (the recipe's ``controller`` block)."""

    epsilon: float = 0.25
    """Probability of a uniformly random action instead of the planned one (the random one
    is the planned one a quarter of the time): enough detours and bumps that the data covers
    the cells beside the routes, while every goal is still reached well within a segment."""

    def __post_init__(self) -> None:
        eps = self.epsilon
        if isinstance(eps, bool) or not isinstance(eps, (int, float)) or not 0 <= eps <= 1:
            raise QPRLError(f"Expert setting epsilon must be a probability in [0, 1], got "
                            f"{eps!r}.")


class GridExpert:
    """A goal policy: ``act(observation (N, >= 2), desired_goal (N, 2)) -> (N,) actions``."""

    def __init__(self, oracle: GridOracle, config: GridExpertConfig | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.oracle = oracle
        self.config = config or GridExpertConfig()
        self.rng = rng if rng is not None else np.random.default_rng()
        self.name = f"GridWorld expert (epsilon {self.config.epsilon})"

    def noise_free(self) -> GridExpert:
        """The same planner without random actions (for evaluation and tests)."""
        return GridExpert(self.oracle, replace(self.config, epsilon=0.0), rng=self.rng)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        obs = np.asarray(observation, dtype=np.float64)
        goal = np.asarray(desired_goal, dtype=np.float64)
        if obs.ndim != 2 or obs.shape[1] < 2 or goal.shape != (obs.shape[0], 2):
            raise QPRLError("GridExpert.act expects observation (N, 2) [row, col] and "
                            f"desired_goal (N, 2); got {obs.shape} and {goal.shape}.")
        here = self.oracle.cell_indices(obs[:, :2], "observations")
        there = self.oracle.cell_indices(goal, "goals")
        action = self.oracle.greedy_actions[here, there]
        eps = self.config.epsilon
        if eps > 0:
            random = self.rng.random(len(action)) < eps
            action = np.where(random, self.rng.integers(4, size=len(action)), action)
        return action.astype(np.int64)
