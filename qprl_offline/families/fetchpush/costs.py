"""FetchPush incline cost: pushing the object up a virtual slope on the table costs more.

DESIGN.md section 3. The table gets a virtual incline h(p) = grade * (p - origin) . u, with
p the object's (x, y) (flat observation dims 3, 4; achieved_goal = object_pos) and u the
unit vector of the recipe's ``uphill`` direction. A step from obs to next_obs costs

    c = time_cost + move(|p' - p|, h(p') - h(p)) + hazard(p, p') + w_effort * |g' - g|

where move and hazard are the rule every model here shares (``costs.DirectionalCost``: w_up
per metre pushed straight uphill on a grade of grade_ref, w_down downhill, w_flat across the
slope, the min_rate floor; the hazard penalty P on each step that takes the object into a
hazard box, or P/2 on entry and P/2 on exit in the symmetric variant), and g = obs[...,
effort_dims] is the gripper position: moving the gripper costs a little energy, with or
without the object. The gripper and time terms do not depend on direction, so the
asymmetric model is again its symmetric twin plus the potential U = k_pot * h + (P/2) *
[object in hazard]: c_asym - c_sym = U(p') - U(p) where the clip does not bind, and round
trips cost the same under both.

Units (per metre, per step). FetchPush-v4 samples object and goal (x, y) within 0.15 m of
the initial gripper position (1.363, 0.749), so a task moves the object 0.05-0.35 m (0.19 m
on average) in a 50-step episode; the gripper travels ~0.5 m (approach, line up, push).
With w_flat = 1 per metre a 0.2 m push costs 0.2 across the slope, 0.4 straight up the
default incline and 0.1 down it; gripper energy w_effort = 0.1 per metre adds ~0.05 and
time_cost = 0.003 per step ~0.05-0.1 over 16-30 steps. So the object's move is ~60 % of a
push's cost, the gripper 10-20 % and time the rest: where the object goes dominates, while
idling and flailing still cost. Measured on 100 seeds of the scripted expert (noise-free,
until its first success, 16 steps: object 0.15 m, gripper 0.48 m): 63 % object, 19 %
gripper, 19 % time, 0.26 per push before hazards. grade = grade_ref = 0.25 makes straight
pushes along u run at exactly w_up / w_down (2 and 0.5, the paper's GridWorld ratio), so
crossing the sampled square (0.3 m) costs 0.6 uphill and 0.15 downhill; with grade <= 1.8 *
grade_ref the min_rate clip never binds on this plane. The hazard penalty 0.5 is about two
typical pushes, or 0.5 m of extra flat pushing: a detour around a hazard's end pays when it
is shorter than that. Learners divide costs by the data's median step cost, so only these
ratios matter, not the absolute scale.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from qprl_offline.costs import (
    RATE_KEYS,
    CostModel,
    DirectionalCost,
    check_dims,
    check_hazard_boxes,
    check_rate_params,
    in_boxes,
    parse_pair,
    parse_shared_fields,
    select_dims,
    strict_fields,
)
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import describe_cost_config

FETCH_START_XY = (1.363, 0.749)
"""FetchPush-v4's initial gripper (x, y); object and goal (x, y) are sampled within 0.15 m."""
FETCH_TABLE_XY = (1.05, 1.55, 0.40, 1.10)
"""(xmin, xmax, ymin, ymax) of FetchPush's table top (table0 in push.xml, at z = 0.4)."""


@dataclass(frozen=True)
class InclineCostConfig:
    """Parameters of the FetchPush incline cost (see the module docstring for the formula
    and for why the defaults have the sizes they have)."""

    uphill: tuple[float, float] = (1.0, 0.0)
    """World (x, y) direction of the incline's rise (normalised here); +x is away from the
    robot."""
    grade: float = 0.25
    """Virtual height gained per metre along ``uphill`` (>= 0; 0 is a flat table)."""
    origin: tuple[float, float] = FETCH_START_XY
    """World (x, y) where h = 0 (only shifts the reported elevation)."""
    position_dims: tuple[int, ...] = (3, 4)
    """Observation indices of the object's (x, y)."""
    effort_dims: tuple[int, ...] = (0, 1, 2)
    """Observation indices of the gripper position whose motion costs energy."""
    w_flat: float = 1.0
    """Cost per metre the object moves across the slope (or on a flat table)."""
    w_up: float = 2.0
    """Cost per metre the object moves straight uphill on a grade of ``grade_ref``."""
    w_down: float = 0.5
    """Cost per metre the object moves straight downhill on a grade of ``grade_ref``."""
    grade_ref: float = 0.25
    """Grade at which w_up / w_down apply; equal to ``grade`` by default."""
    min_rate: float = 0.1
    """Floor on the object's movement cost per metre, for grades steeper than grade_ref."""
    w_effort: float = 0.1
    """Cost per metre the gripper moves (>= 0)."""
    time_cost: float = 0.003
    """Cost of every step (> 0)."""
    hazard_boxes: tuple[tuple[float, float, float, float], ...] = ()
    """(xmin, xmax, ymin, ymax) table patches, in world (x, y), the object should avoid."""
    hazard_penalty: float = 0.5
    """Cost added on each step that takes the object into a hazard box (each entry is one
    violation); the symmetric variant charges half of it on entry and half on exit."""
    symmetric: bool = False
    """Direction-independent variant with the same round-trip costs."""
    name: str = ""
    """Free-form label, e.g. 'fetchpush-asym'."""


class InclineCostModel(CostModel):
    """Asymmetric (or symmetric) cost of pushing an object over a virtual table incline."""

    type_name: ClassVar[str] = "incline"

    def __init__(self, config: InclineCostConfig) -> None:
        _check_params(config)
        self.config = config
        self.position_dims = tuple(config.position_dims)
        self.effort_dims = tuple(config.effort_dims)
        self.time_cost = float(config.time_cost)
        self.rates = DirectionalCost.of(config)
        self._uphill = np.asarray(config.uphill, dtype=np.float64)
        self._uphill /= np.linalg.norm(self._uphill)
        self._origin = np.asarray(config.origin, dtype=np.float64)
        self._hazard_boxes = np.asarray(config.hazard_boxes, dtype=np.float64).reshape(-1, 4)

    # ----- geometry of the cost ------------------------------------------------------------

    def elevation_at(self, positions: np.ndarray) -> np.ndarray:
        """h = grade * (p - origin) . u at object positions (..., 2)."""
        xy = np.asarray(positions, dtype=np.float64)
        return self.config.grade * ((xy - self._origin) @ self._uphill)

    def hazard_at(self, positions: np.ndarray) -> np.ndarray:
        return in_boxes(np.asarray(positions, dtype=np.float64), self._hazard_boxes)

    def potential_at(self, positions: np.ndarray) -> np.ndarray:
        """U = k_pot * h + (P/2) * [in hazard]; identically 0 for the symmetric model."""
        return self.rates.potential(self.elevation_at(positions), self.hazard_at(positions))

    # ----- the cost ------------------------------------------------------------------------

    def movement_cost(self, p: np.ndarray, p_next: np.ndarray) -> np.ndarray:
        """The incline part of the cost of moving the object p -> p_next (no time, hazard
        or gripper term)."""
        p = np.asarray(p, dtype=np.float64)
        p_next = np.asarray(p_next, dtype=np.float64)
        length = np.linalg.norm(p_next - p, axis=-1)
        return self.rates.movement(length, self.elevation_at(p_next) - self.elevation_at(p))

    def segment_cost(self, p: np.ndarray, p_next: np.ndarray) -> np.ndarray:
        """Time, incline and hazard cost of an object move; ``cost`` adds gripper energy."""
        p = np.asarray(p, dtype=np.float64)
        p_next = np.asarray(p_next, dtype=np.float64)
        hazard = self.rates.hazard_cost(self.hazard_at(p), self.hazard_at(p_next))
        return self.time_cost + self.movement_cost(p, p_next) + hazard

    def effort_cost(self, obs: np.ndarray, next_obs: np.ndarray) -> np.ndarray:
        """w_effort * |g' - g| for the gripper position g = obs[..., effort_dims]."""
        g = select_dims(obs, self.effort_dims, "effort_dims")
        g_next = select_dims(next_obs, self.effort_dims, "effort_dims")
        return self.config.w_effort * np.linalg.norm(g_next - g, axis=-1)

    def cost(self, obs: np.ndarray, action: np.ndarray | None, next_obs: np.ndarray) -> np.ndarray:
        """Step cost (float64, obs.shape[:-1]): the object's segment cost plus gripper energy.
        ``action`` is not charged: the gripper's actual motion is."""
        segment = self.segment_cost(self.positions(obs), self.positions(next_obs))
        return segment + self.effort_cost(obs, next_obs)

    # ----- description ---------------------------------------------------------------------

    def describe(self) -> dict[str, Any]:
        out = describe_cost_config(self.type_name, self.config)
        return out

    def __repr__(self) -> str:
        kind = "symmetric" if self.config.symmetric else "asymmetric"
        label = f" {self.config.name!r}" if self.config.name else ""
        return (f"InclineCostModel({kind}{label}, uphill {list(self.config.uphill)}, grade "
                f"{self.config.grade}, {len(self.config.hazard_boxes)} hazard boxes)")


def _check_params(cfg: InclineCostConfig) -> None:
    check_rate_params(cfg, extra_finite=("grade", "w_effort"))
    if cfg.grade < 0:
        raise QPRLError(f"Cost config grade must be >= 0 (set the direction with 'uphill'), "
                        f"got {cfg.grade}.")
    if cfg.w_effort < 0:
        raise QPRLError(f"Cost config w_effort must be >= 0, got {cfg.w_effort}.")
    for key in ("uphill", "origin"):
        pair = getattr(cfg, key)
        if len(pair) != 2 or not all(math.isfinite(v) for v in pair):
            raise QPRLError(f"Cost config {key} must be an (x, y) pair of finite numbers, got "
                            f"{list(pair)}.")
    if math.hypot(*cfg.uphill) == 0:
        raise QPRLError("Cost config uphill is the zero vector; give the (x, y) direction the "
                        "incline rises towards, e.g. [1, 0] for +x (away from the robot).")
    check_dims(cfg.position_dims, "position_dims")
    if len(cfg.position_dims) != 2:
        raise QPRLError(f"The incline cost needs two position_dims (the object's x, y), got "
                        f"{list(cfg.position_dims)}.")
    check_dims(cfg.effort_dims, "effort_dims")
    check_hazard_boxes(cfg.hazard_boxes)
    xmin, xmax, ymin, ymax = FETCH_TABLE_XY
    for box in cfg.hazard_boxes:
        cx, cy = (box[0] + box[1]) / 2, (box[2] + box[3]) / 2
        if not (xmin <= cx <= xmax and ymin <= cy <= ymax):
            raise QPRLError(
                f"Hazard box {list(box)} is centred at {[cx, cy]}, off FetchPush's table top "
                f"(x in [{xmin}, {xmax}], y in [{ymin}, {ymax}]); give it in world (x, y), "
                f"near the start position {list(FETCH_START_XY)}."
            )


def build_incline_model(config: Mapping[str, Any]) -> InclineCostModel:
    """An InclineCostModel from a config dict (``type: incline``; unknown keys are errors)."""
    kwargs = strict_fields(InclineCostConfig, config, "the incline cost config",
                           extra=("type", "library_version"))
    parse_shared_fields(kwargs, numbers=(*RATE_KEYS, "grade", "w_effort"),
                        dims=("position_dims", "effort_dims"))
    for key in ("uphill", "origin"):
        if key in kwargs:
            kwargs[key] = parse_pair(kwargs[key], key)
    return InclineCostModel(InclineCostConfig(**kwargs))
