"""MountainCar's hill-effort cost (``type: hill_effort``): the paper's appendix B costs.

Accelerating uphill costs w_up = 1 per step, accelerating downhill w_down = 0.1, and every
step costs time_cost (coasting costs only that). "Uphill" means the applied force points
the way the track rises at the car's position: with u the force in [-1, 1] (MountainCar-v0's
action a in {0, 1, 2} is u = a - 1; MountainCarContinuous-v0's action is u = clip(a, -1, 1))
and slope(x) = 3 cos(3 x) the track's slope, the force points uphill when u * slope(x) > 0,
i.e. against gravity's pull along the track. A continuous force is charged in proportion to
|u|. Optionally, w_climb charges each unit of height h = sin(3 x) the car gains (the work
done against gravity, whoever supplies it: engine or momentum). Per step, from obs to
next_obs with positions x, x' and dh = h(x') - h(x):

    asymmetric:  c = time_cost + |u| * (w_up if u slope(x) > 0, w_down if < 0) + w_climb relu(dh)
    symmetric:   c = time_cost + |u| * w_mid                                  + w_climb |dh| / 2

with w_mid = (w_up + w_down) / 2 (0.55), and |u| * w_mid on the measure-zero set slope = 0
in both. Both are >= time_cost > 0. Written as one sum, with k = (w_up - w_down) / 2 (0.45):

    c_asym = c_sym + k * u * sign(slope(x)) + (w_climb / 2) * (h(x') - h(x))

**Where the potential identity holds, and where it does not.** The climb term is exactly
symmetric + potential: relu(dh) = |dh| / 2 + dh / 2, so its asymmetric part is
U(x') - U(x) with U = (w_climb / 2) h (``potential_at``), with no clip anywhere. The effort
term's asymmetric part, k * u * sign(slope(x)), is **not** a potential difference: it
depends on the force, not on where the car goes. A car held still on a slope by an uphill
push (MountainCarContinuous-v0 does it with u = 2.5 cos(3 x) / 1.5 wherever |cos(3 x)| <=
0.6, around the valley bottom) makes a self-loop s -> s that costs k |u| more than in the
symmetric model, and no potential difference is non-zero on a self-loop. So with
w_up != w_down the two models differ on closed paths and do not share their optimal
policies, and C*_asym - C*_sym is not U(g) - U(s): under the asymmetric cost the cheap way
to pump energy is to push on the descents (0.1 a step) and coast on the climbs (the
expert's ``descent_only`` mode: 12 instead of 62 to MountainCar-v0's flag), while under the
symmetric one the two ways cost about the same (54 and 52) and pumping on the climbs too is
faster.
``potential_at`` returns only the exact part, (w_climb / 2) h, which is 0 for the
appendix's costs (w_climb = 0). With w_up = w_down the model is exactly symmetric +
potential.

Units: a step at full force costs 1 uphill and 0.1 downhill, as in the appendix. The
noise-free expert (``expert``) pumps for 133 steps from the valley bottom to the flag of
MountainCar-v0 (129 in the continuous env); it pushes uphill more often than downhill (it
is slower on the climbs), so that task costs 62 asymmetric against 52 symmetric (47 and 40
in the continuous env), while coasting from the flag back down costs 0.5 (time only).
time_cost = 0.01 makes a 200-step episode of standing still cost 2: cheap, as the appendix
asks, but not free.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from qprl_offline.costs import CostModel, check_dims, parse_shared_fields, strict_fields
from qprl_offline.errors import QPRLError
from qprl_offline.families.base import describe_cost_config
from qprl_offline.families.mountaincar.track import height, slope

DISCRETE_ACTIONS = 3
"""MountainCar-v0's actions: 0 push left, 1 no push, 2 push right."""


@dataclass(frozen=True)
class HillEffortConfig:
    """Parameters of the hill-effort cost (formulas and sizes in the module docstring)."""

    w_up: float = 1.0
    """Cost of one step at full force pointing uphill."""
    w_down: float = 0.1
    """Cost of one step at full force pointing downhill."""
    time_cost: float = 0.01
    """Cost of every step, coasting included (> 0)."""
    w_climb: float = 0.0
    """Cost per unit of height h = sin(3 x) gained (the symmetric twin: half per unit
    changed either way); the exactly conservative part, off in the appendix's costs."""
    position_dims: tuple[int, ...] = (0,)
    """Observation index of the car's position."""
    symmetric: bool = False
    """The direction-free twin: every push costs (w_up + w_down) / 2 per unit force."""
    name: str = ""
    """Free-form label, e.g. 'mountaincar-asym'."""


class HillEffortCostModel(CostModel):
    """The appendix's MountainCar cost (asymmetric) or its symmetric twin."""

    type_name: ClassVar[str] = "hill_effort"

    def __init__(self, config: HillEffortConfig) -> None:
        _check_params(config)
        self.config = config
        self.position_dims = tuple(config.position_dims)
        self.time_cost = float(config.time_cost)

    @property
    def w_mid(self) -> float:
        """The symmetric rate per unit force: the mean of the uphill and downhill rates."""
        return 0.5 * (self.config.w_up + self.config.w_down)

    @property
    def k_effort(self) -> float:
        """Half the uphill-downhill gap: c_asym - c_sym = k u sign(slope) + climb part."""
        return 0.5 * (self.config.w_up - self.config.w_down)

    # ----- geometry of the cost ------------------------------------------------------------

    def elevation_at(self, positions: np.ndarray) -> np.ndarray:
        """h = sin(3 x) at positions (..., 1)."""
        return height(np.asarray(positions, dtype=np.float64)[..., 0])

    def hazard_at(self, positions: np.ndarray) -> np.ndarray:
        """MountainCar has no hazards."""
        return np.zeros(np.shape(positions)[:-1], dtype=bool)

    def potential_at(self, positions: np.ndarray) -> np.ndarray:
        """The exact conservative part, (w_climb / 2) h; 0 for the symmetric model (the
        effort's asymmetry has no potential: see the module docstring)."""
        if self.config.symmetric:
            return np.zeros(np.shape(positions)[:-1])
        return 0.5 * self.config.w_climb * self.elevation_at(positions)

    # ----- the cost ------------------------------------------------------------------------

    def segment_cost(self, p: np.ndarray, p_next: np.ndarray) -> np.ndarray:
        """The part of a step's cost that positions alone decide: time and climbing."""
        dh = self.elevation_at(p_next) - self.elevation_at(p)
        climb = 0.5 * np.abs(dh) if self.config.symmetric else np.maximum(dh, 0.0)
        return self.time_cost + self.config.w_climb * climb

    def effort_cost(self, positions: np.ndarray, force: np.ndarray) -> np.ndarray:
        """|u| times the uphill or downhill rate at the car's position (or w_mid either way
        in the symmetric model)."""
        if self.config.symmetric:
            return self.w_mid * np.abs(force)
        side = np.sign(force * slope(np.asarray(positions, dtype=np.float64)[..., 0]))
        return self.w_mid * np.abs(force) + self.k_effort * np.abs(force) * side

    def cost(self, obs: np.ndarray, action: np.ndarray | None, next_obs: np.ndarray) -> np.ndarray:
        """Step cost (float64, obs.shape[:-1]): time, climbing and the applied force's effort.
        ``action`` is required: integer indices of MountainCar-v0 or float forces (..., 1)
        of MountainCarContinuous-v0 (see :func:`applied_force`)."""
        p, p_next = self.positions(obs), self.positions(next_obs)
        force = applied_force(action, p.shape[:-1])
        return self.segment_cost(p, p_next) + self.effort_cost(p, force)

    # ----- description ---------------------------------------------------------------------

    def describe(self) -> dict[str, Any]:
        out = describe_cost_config(self.type_name, self.config)
        return out

    def __repr__(self) -> str:
        cfg = self.config
        kind = "symmetric" if cfg.symmetric else "asymmetric"
        label = f" {cfg.name!r}" if cfg.name else ""
        return (f"HillEffortCostModel({kind}{label}, push uphill {cfg.w_up} / downhill "
                f"{cfg.w_down} per step, time {cfg.time_cost}, climb {cfg.w_climb})")


def applied_force(action: Any, batch_shape: tuple[int, ...]) -> np.ndarray:
    """The force u in [-1, 1] (float64, ``batch_shape``) of MountainCar actions.

    Integer actions are MountainCar-v0's indices, shape ``batch_shape`` (or with a trailing
    axis of 1): u = a - 1. Float actions are MountainCarContinuous-v0's forces, shape
    ``batch_shape + (1,)``: u = clip(a, -1, 1), as the env clips them. A float action without
    that trailing axis is refused: it could be either kind.
    """
    if action is None:
        raise QPRLError("The hill_effort cost charges the applied force, so it needs the "
                        "actions: pass them to cost(obs, action, next_obs).")
    a = np.asarray(action)
    if a.dtype.kind in "iu":
        if a.shape == (*batch_shape, 1):
            a = a[..., 0]
        if a.shape != batch_shape:
            raise QPRLError(f"MountainCar-v0 actions for observations of batch shape "
                            f"{batch_shape} must have shape {batch_shape}, got {a.shape}.")
        if ((a < 0) | (a >= DISCRETE_ACTIONS)).any():
            raise QPRLError(f"MountainCar-v0 actions are 0 (push left), 1 (none) and 2 (push "
                            f"right); got {sorted(set(np.unique(a).tolist()))}.")
        return a.astype(np.float64) - 1.0
    if a.dtype.kind == "f":
        if a.shape != (*batch_shape, 1):
            raise QPRLError(
                f"Float actions must be MountainCarContinuous-v0 forces of shape "
                f"{(*batch_shape, 1)} for these observations, got {a.shape}. MountainCar-v0's "
                "discrete actions must be passed as integer indices 0/1/2, not floats.")
        if not np.isfinite(a).all():
            raise QPRLError("MountainCar forces must be finite numbers; got NaN or inf.")
        return np.clip(a[..., 0].astype(np.float64), -1.0, 1.0)
    raise QPRLError(f"MountainCar actions must be integer indices or float forces, got dtype "
                    f"{a.dtype}.")


def _check_params(cfg: HillEffortConfig) -> None:
    for key in ("w_up", "w_down", "time_cost", "w_climb"):
        value = getattr(cfg, key)
        if not np.isfinite(value):
            raise QPRLError(f"Cost config {key} must be a finite number, got {value!r}.")
    if cfg.time_cost <= 0:
        raise QPRLError(f"Cost config time_cost must be > 0 so that every step costs "
                        f"something (coasting included); got {cfg.time_cost}.")
    if not 0 <= cfg.w_down <= cfg.w_up:
        raise QPRLError(f"Cost config weights must satisfy 0 <= w_down <= w_up (pushing "
                        f"uphill costs at least as much as pushing downhill); got "
                        f"w_down={cfg.w_down}, w_up={cfg.w_up}.")
    if cfg.w_climb < 0:
        raise QPRLError(f"Cost config w_climb must be >= 0, got {cfg.w_climb}.")
    check_dims(cfg.position_dims, "position_dims")
    if len(cfg.position_dims) != 1:
        raise QPRLError(f"The hill_effort cost reads one position dim (the car's x), got "
                        f"{list(cfg.position_dims)}.")


def build_hill_effort_model(config: Mapping[str, Any]) -> HillEffortCostModel:
    """A HillEffortCostModel from a config dict (``type: hill_effort``; unknown keys are
    errors)."""
    kwargs = strict_fields(HillEffortConfig, config, "the hill_effort cost config",
                           extra=("type", "library_version"))
    parse_shared_fields(kwargs, numbers=("w_up", "w_down", "time_cost", "w_climb"),
                        dims=("position_dims",))
    return HillEffortCostModel(HillEffortConfig(**kwargs))
