"""The Asymmetric GridWorld env (``qprl/AsymGridWorld-v0``): a gymnasium goal env on a grid.

- **actions**: ``Discrete(4)``: 0 up, 1 down, 2 left, 3 right; a move into a wall or off the
  grid leaves the agent in its cell (a bump).
- **observations**: goal dicts, float32: ``observation`` = ``achieved_goal`` = the agent's
  cell [row, col], ``desired_goal`` = the goal cell [row, col]. The terrain height is not an
  observation: it belongs to the cost model (a relabel with another terrain must not change
  the data), it is a fixed function of the cell a learner can fit, and keeping the state equal
  to the achieved goal makes every goal a state, which quasimetric learners need.
- **success**: the agent is in the goal cell (distance 0; protocols use a radius of 0.5
  cells). The step that reaches it returns ``terminated=True`` and reward 1 (the env's own
  sparse reward; relabelled datasets and ``CostWrapper`` replace it with -cost).
- **reset options**: ``reset_cell`` and ``goal_cell`` ([row, col] of free cells), as
  PointMaze's; either left out is drawn uniformly from the free cells (the goal never on the
  start).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import gymnasium as gym
import numpy as np

from qprl_offline.errors import QPRLError
from qprl_offline.families.gridworld.geometry import ACTION_NAMES, MOVES, GridGeometry

ENV_ID = "qprl/AsymGridWorld-v0"
ENTRY_POINT = "qprl_offline.families.gridworld.env:AsymGridWorldEnv"
DEFAULT_HORIZON = 400
"""The registered step limit: 4.5 times the longest shortest path of the shipped map (88
moves; the corner-to-corner headline task takes 68), room for a learner's detours."""
RESET_OPTIONS = ("reset_cell", "goal_cell")


class AsymGridWorldEnv(gym.Env):
    """A 2-D grid of free cells and walls; the agent moves one cell per step to its goal."""

    metadata = {"render_modes": ["ansi"], "render_fps": 4}

    def __init__(self, grid_map: str | Sequence[str] = "asym20",
                 render_mode: str | None = None) -> None:
        self.geometry = GridGeometry.from_map(grid_map)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise QPRLError(f"AsymGridWorld render_mode must be None or 'ansi', got "
                            f"{render_mode!r}.")
        self.render_mode = render_mode
        high = np.array([self.geometry.rows - 1, self.geometry.cols - 1], dtype=np.float32)

        def box() -> gym.spaces.Box:
            return gym.spaces.Box(np.zeros(2, dtype=np.float32), high, dtype=np.float32)

        self.observation_space = gym.spaces.Dict(
            {"observation": box(), "achieved_goal": box(), "desired_goal": box()})
        self.action_space = gym.spaces.Discrete(len(MOVES))
        self.cell: tuple[int, int] = tuple(int(v) for v in self.geometry.cells[0])
        self.goal: tuple[int, int] = tuple(int(v) for v in self.geometry.cells[-1])

    # ----- gymnasium API --------------------------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = sorted(set(options) - set(RESET_OPTIONS))
        if unknown:
            raise QPRLError(f"AsymGridWorld reset options {unknown} are unknown; it takes "
                            f"{list(RESET_OPTIONS)} ([row, col] of free cells).")
        start = self._cell_option(options, "reset_cell")
        goal = self._cell_option(options, "goal_cell")
        if start is not None and start == goal:
            raise QPRLError(f"AsymGridWorld reset_cell and goal_cell are the same cell "
                            f"{list(start)}; an episode must have somewhere to go.")
        self.cell = start if start is not None else self._random_cell(avoid=goal)
        self.goal = goal if goal is not None else self._random_cell(avoid=self.cell)
        return self._obs(), {"success": False}

    def step(self, action: Any):
        self.cell = self.geometry.step(self.cell, self._action_index(action))
        success = self.cell == self.goal
        return self._obs(), float(success), success, False, {"success": success}

    def render(self) -> str | None:
        if self.render_mode != "ansi":
            return None
        return self.geometry.render({self.goal: "G", self.cell: "A"}) + "\n"

    # ----- helpers --------------------------------------------------------------------------

    def _obs(self) -> dict[str, np.ndarray]:
        here = np.array(self.cell, dtype=np.float32)
        return {"observation": here, "achieved_goal": here.copy(),
                "desired_goal": np.array(self.goal, dtype=np.float32)}

    def _random_cell(self, avoid: tuple[int, int] | None) -> tuple[int, int]:
        cells = self.geometry.cells
        if avoid is not None:
            cells = cells[(cells != np.asarray(avoid)).any(axis=1)]
        return tuple(int(v) for v in cells[self.np_random.integers(len(cells))])

    def _cell_option(self, options: Mapping[str, Any], key: str) -> tuple[int, int] | None:
        if options.get(key) is None:
            return None
        value = np.asarray(options[key])
        if value.shape != (2,) or not np.issubdtype(value.dtype, np.number) or not np.all(
                value == np.round(value)):
            raise QPRLError(f"AsymGridWorld reset option {key} must be a cell [row, col] of two "
                            f"integers, got {options[key]!r}.")
        cell = (int(value[0]), int(value[1]))
        if not bool(self.geometry.is_free(cell)):
            where = "a wall" if bool(self.geometry.in_bounds(cell)) else "off the grid"
            raise QPRLError(
                f"AsymGridWorld reset option {key} {list(cell)} is {where} of the "
                f"{self.geometry.rows}x{self.geometry.cols} map; pick a free ('.') cell, e.g. "
                f"{[list(map(int, c)) for c in self.geometry.cells[:3]]}."
            )
        return cell

    def _action_index(self, action: Any) -> int:
        value = np.asarray(action)
        if (value.size != 1 or not np.issubdtype(value.dtype, np.number)
                or value.reshape(-1)[0] != np.round(value.reshape(-1)[0])
                or not 0 <= int(value.reshape(-1)[0]) < len(MOVES)):
            raise QPRLError(f"AsymGridWorld takes one action index in 0..{len(MOVES) - 1} "
                            f"({', '.join(ACTION_NAMES)}), got {action!r}.")
        return int(value.reshape(-1)[0])


def register() -> None:
    """Make ``qprl/AsymGridWorld-v0`` known to ``gym.make`` (once)."""
    if ENV_ID not in gym.registry:
        gym.register(ENV_ID, entry_point=ENTRY_POINT, max_episode_steps=DEFAULT_HORIZON)
