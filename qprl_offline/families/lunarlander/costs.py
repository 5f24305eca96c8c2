"""LunarLander fuel cost (``type: fuel``): upward thrust costs more than lateral thrust.

The paper's appendix B prices main-engine fuel at 3 per unit and side-engine fuel at 1,
and counts a crash. A unit of fuel is one step of an engine at full power. Which engine
burns how much follows the env's own throttle law (gymnasium's lunar_lander.py, ``step``):

- discrete actions (0 nothing, 1 left engine, 2 main engine, 3 right engine): the engine
  that fires burns one unit, m = [a == 2], s = [a in (1, 3)];
- continuous actions [main, lateral], clipped to [-1, 1] as the env clips them: the main
  engine fires only for main > 0, at power m = (main + 1) / 2 in (0.5, 1]; the side
  engines only for |lateral| > 0.5, at power s = |lateral| in (0.5, 1].

A step from obs to next_obs with action a costs

    c = time_cost + w_main * m(a) + w_side * s(a) + crash_penalty * [next_obs crashed, obs not]

with the CRASHED flag of ``LunarGoalEnv``'s observation (dim 9), so ``cost`` is a pure,
vectorised function of (obs, action, next_obs): relabelling a logged dataset gives exactly
the cost the live wrapper reports. ``segment_cost`` is the action-free part (time and
crash); ``cost`` adds the fuel.

**The symmetric twin** (``symmetric: true``) prices both engines at the mean,
(w_main + w_side) / 2 = 2 per unit. The asymmetric model is that twin plus
(w_main - w_side) / 2 * (m - s) = m - s per step: a surcharge of 1 per unit of upward
thrust and a rebate of 1 per unit of lateral thrust. This is **not** a potential
difference U(s') - U(s): hovering in place is a closed path in state space on which the
main engine burns every step, so the surcharge sums to more than zero around it. The
asymmetry is dissipative and action-dependent, unlike the maze terrain's; ``potential_at``
is therefore identically 0 for both models (there is no conservative part to recover).
Both share the time cost and the crash penalty (a crash ends the episode, so there is no
exit to split a penalty over).

Units, measured with gymnasium's heuristic, noise free, seeds 0..99: a continuous landing
takes 207 steps and burns 88.9 units of main and 17.0 of side fuel (asymmetric 284, the
symmetric twin 212); a discrete one 253 steps, 95.1 main and 25.4 side (311 and 241).
time_cost = 0.05 per step adds ~10-13 to an episode (3-4 %), enough that standing still is
never free. crash_penalty = 100 is the paper's crash reward, about a third of a landing's
fuel: a crash is one constraint violation, which the safety layer counts, while the
protocols' success bonus (1000, twice the costliest task's mean C*) puts a crash's return
below that of all but the slowest landings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from qprl_offline.costs import CostModel, parse_shared_fields, strict_fields
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import describe_cost_config
from qprl_offline.families.lunarlander.goal_env import CRASHED

DISCRETE_ACTIONS = 4
"""LunarLander's discrete actions: 0 nothing, 1 left engine, 2 main engine, 3 right engine."""
MAIN, LEFT, RIGHT = 2, 1, 3
FUEL_NUMBERS = ("w_main", "w_side", "time_cost", "crash_penalty")
"""The numeric keys of a fuel cost config."""


@dataclass(frozen=True)
class FuelCostConfig:
    """Parameters of the LunarLander fuel cost (module docstring: formula and sizes)."""

    w_main: float = 3.0
    """Cost per unit of main-engine fuel (one step at full power)."""
    w_side: float = 1.0
    """Cost per unit of side-engine fuel."""
    time_cost: float = 0.05
    """Cost of every step (> 0)."""
    crash_penalty: float = 100.0
    """Cost of the step that crashes (game over or off the screen): one violation."""
    symmetric: bool = False
    """Price both engines at (w_main + w_side) / 2: the direction-independent twin."""
    name: str = ""
    """Free-form label, e.g. 'lunarlander-asym'."""


def fuel_units(action: Any, batch_shape: tuple[int, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(main, side) fuel units (float64, ``batch_shape``) of LunarLander actions.

    The action's shape says its space: ``batch_shape`` or ``batch_shape + (1,)`` are
    discrete indices (integers, or floats holding whole numbers), ``batch_shape + (4,)``
    one-hot discrete vectors, ``batch_shape + (2,)`` continuous [main, lateral].
    """
    a = np.asarray(action)
    if a.shape in (batch_shape, (*batch_shape, 1), (*batch_shape, DISCRETE_ACTIONS)):
        index = _discrete_index(a, batch_shape)
        return ((index == MAIN).astype(np.float64),
                ((index == LEFT) | (index == RIGHT)).astype(np.float64))
    if a.shape == (*batch_shape, 2):
        a = np.clip(a.astype(np.float64), -1.0, 1.0)  # the env clips first
        main = np.where(a[..., 0] > 0.0, (np.clip(a[..., 0], 0.0, 1.0) + 1.0) * 0.5, 0.0)
        lateral = np.abs(a[..., 1])
        side = np.where(lateral > 0.5, np.clip(lateral, 0.5, 1.0), 0.0)
        return main, side
    raise QPRLError(
        f"LunarLander actions for observations of batch shape {batch_shape} must have shape "
        f"{batch_shape} (discrete indices 0..3), {(*batch_shape, DISCRETE_ACTIONS)} (one-hot) "
        f"or {(*batch_shape, 2)} (continuous [main, lateral]); got {a.shape}."
    )


def _discrete_index(a: np.ndarray, batch_shape: tuple[int, ...]) -> np.ndarray:
    if a.shape == (*batch_shape, DISCRETE_ACTIONS) and a.shape != batch_shape:
        hot = a.astype(np.float64)
        if not (np.isin(hot, (0.0, 1.0)).all() and (hot.sum(axis=-1) == 1.0).all()):
            raise QPRLError("Discrete LunarLander actions of 4 values per step must be one-hot "
                            "vectors (one 1, three 0s).")
        return hot.argmax(axis=-1)
    index = a.reshape(batch_shape)
    whole = index.dtype.kind in "iu" or (
        index.dtype.kind == "f" and bool((np.isfinite(index) & (index == np.round(index))).all()))
    if not whole or ((index < 0) | (index >= DISCRETE_ACTIONS)).any():
        raise QPRLError(f"Discrete LunarLander actions must be whole numbers 0..3 (nothing, "
                        f"left, main, right), got {np.unique(index).ravel()[:6].tolist()}.")
    return index.astype(np.int64)


class FuelCostModel(CostModel):
    """Fuel, time and crash cost of a LunarLander step (module docstring)."""

    type_name: ClassVar[str] = "fuel"
    position_dims = (0, 1, CRASHED)
    """What the cost reads off a state: x, y (the elevation is y) and the crash flag."""

    def __init__(self, config: FuelCostConfig) -> None:
        _check_params(config)
        self.config = config
        self.time_cost = float(config.time_cost)
        mean = 0.5 * (config.w_main + config.w_side)
        self.w_main = mean if config.symmetric else float(config.w_main)
        self.w_side = mean if config.symmetric else float(config.w_side)

    # ----- geometry of the cost ------------------------------------------------------------

    def elevation_at(self, positions: np.ndarray) -> np.ndarray:
        """The altitude y (state units; the pad is at 0)."""
        return np.asarray(positions, dtype=np.float64)[..., 1]

    def hazard_at(self, positions: np.ndarray) -> np.ndarray:
        """Crashed: the flag (third position entry) is set."""
        return np.asarray(positions, dtype=np.float64)[..., 2] > 0.5

    def potential_at(self, positions: np.ndarray) -> np.ndarray:
        """Identically 0: the fuel asymmetry is not conservative (module docstring)."""
        return np.zeros(np.shape(positions)[:-1])

    # ----- the cost ------------------------------------------------------------------------

    def segment_cost(self, p: np.ndarray, p_next: np.ndarray) -> np.ndarray:
        """The action-free part of a step's cost: time, plus the penalty on crashing."""
        entered = self.hazard_at(p_next) & ~self.hazard_at(p)
        return self.time_cost + self.config.crash_penalty * entered

    def fuel_cost(self, action: Any, batch_shape: tuple[int, ...]) -> np.ndarray:
        """w_main * m + w_side * s for the fuel units of ``action``."""
        main, side = fuel_units(action, batch_shape)
        return self.w_main * main + self.w_side * side

    def cost(self, obs: np.ndarray, action: np.ndarray | None, next_obs: np.ndarray) -> np.ndarray:
        """Step cost (float64, obs.shape[:-1]): time, fuel and crash. ``action`` is required:
        the fuel is the action's."""
        p, p_next = self.positions(obs), self.positions(next_obs)
        if action is None:
            raise QPRLError("The LunarLander fuel cost charges the action's fuel; pass the "
                            "step's action to cost(obs, action, next_obs).")
        return self.segment_cost(p, p_next) + self.fuel_cost(action, p.shape[:-1])

    # ----- description ---------------------------------------------------------------------

    def describe(self) -> dict[str, Any]:
        out = describe_cost_config(self.type_name, self.config)
        return out

    def __repr__(self) -> str:
        kind = "symmetric" if self.config.symmetric else "asymmetric"
        label = f" {self.config.name!r}" if self.config.name else ""
        return (f"FuelCostModel({kind}{label}, main {self.w_main:g} / side {self.w_side:g} per "
                f"unit, crash {self.config.crash_penalty:g})")


def _check_params(cfg: FuelCostConfig) -> None:
    for key in FUEL_NUMBERS:
        value = getattr(cfg, key)
        if not math.isfinite(value) or value < 0:
            raise QPRLError(f"Fuel cost config {key} must be a finite number >= 0, got "
                            f"{value!r}.")
    if cfg.time_cost <= 0:
        raise QPRLError(f"Fuel cost config time_cost must be > 0 so every step costs "
                        f"something (shortest paths need it); got {cfg.time_cost}.")


def build_fuel_model(config: Mapping[str, Any]) -> FuelCostModel:
    """A FuelCostModel from a config dict (``type: fuel``; unknown keys are errors)."""
    kwargs = strict_fields(FuelCostConfig, config, "the fuel cost config",
                           extra=("type", "library_version"))
    parse_shared_fields(kwargs, numbers=FUEL_NUMBERS, dims=())
    return FuelCostModel(FuelCostConfig(**kwargs))
