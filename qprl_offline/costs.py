"""Traversal cost models: pure, vectorised functions of (obs, action, next_obs).

One object relabels a logged dataset offline and wraps a live env online
(qprl_offline/families/envs.py), so training and evaluation measure the same thing.

This module holds what every family's cost models share: the ``CostModel`` interface, the
direction-dependent rule ``DirectionalCost`` (DESIGN.md section 3) and the config parsers.
The models themselves live in their families (the maze ``TerrainCostModel`` in
families/pointmaze/costs.py, the FetchPush ``InclineCostModel`` in
families/fetchpush/costs.py), which differ only in h, in where the hazards are and in what
else they charge; ``families.registry.build_cost_model`` picks one by the config's
``type``. With p = obs[..., position_dims], L = |p' - p| and dh = h(p') - h(p):

    asymmetric:  c = time_cost + max(w_flat*L + k_up*relu(dh) - k_down*relu(-dh), min_rate*L)
    symmetric:   c = time_cost + max(w_flat*L + k_sym*|dh|,                        min_rate*L)

    k_up = (w_up - w_flat) / grade_ref,  k_down = (w_flat - w_down) / grade_ref,
    k_sym = (k_up - k_down) / 2,

plus hazards: the asymmetric model adds ``hazard_penalty`` P on each step that enters a
hazard region; the symmetric one adds P/2 on each step that enters or leaves one, so that
its cost does not depend on direction at all. On a slope of grade ``grade_ref`` the
asymmetric rate per unit moved is w_up uphill and w_down downhill (defaults 2 and 0.5
against 1 on the flat: the paper's GridWorld ratio). The clip keeps c >= time_cost > 0 on
slopes steeper than grade_ref * (w_flat - min_rate) / (w_flat - w_down).

Before clipping, c_asym = c_sym + U(p') - U(p) with the potential
U = k_pot * h + (P/2) * [in hazard], k_pot = (k_up + k_down) / 2 (``potential_at``): the
asymmetric model is the symmetric one plus a conservative part. So any round trip (any
closed path) costs exactly the same under both models, so does the mean cost over data
whose moves balance, both share their optimal paths, and C*_asym(s, g) =
C*_sym(s, g) + U(g) - U(s): U is the antisymmetric part of the optimal cost-to-go, the
target a learned Phi should match.
"""

from __future__ import annotations

import dataclasses
import math
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from qprl_offline.errors import QPRLError
from qprl_offline.yaml_files import read_yaml

# --------------------------------------------------------------------------------------------
# Base class
# --------------------------------------------------------------------------------------------


def select_dims(obs: np.ndarray, dims: Sequence[int], key: str = "position_dims") -> np.ndarray:
    """obs[..., dims] as float64, with a clear error for too-short observations."""
    obs = np.asarray(obs, dtype=np.float64)
    need = max(dims) + 1
    if obs.ndim == 0 or obs.shape[-1] < need:
        raise QPRLError(
            f"The cost model reads observation dims {list(dims)}, but got "
            f"observations of shape {obs.shape}. Pass the flat 'observation' array, or set "
            f"{key} in the cost config to match."
        )
    return obs[..., list(dims)]


class CostModel(ABC):
    """A strictly positive step cost over flat observations, plus hazards and a description.

    Subclasses implement ``segment_cost`` (on positions), ``elevation_at``, ``hazard_at``
    and ``describe``; the obs-level methods here select the position dims. A model that
    charges for more than the position's move (e.g. gripper energy) overrides ``cost``;
    ``step_info``, and so relabelling and the env wrapper, go through ``cost``.
    """

    position_dims: tuple[int, ...]
    """Indices of the observation that hold the position the cost depends on."""
    time_cost: float
    """Cost of one step even when standing still (> 0, so shortest paths are well defined)."""

    def positions(self, obs: np.ndarray) -> np.ndarray:
        """obs[..., position_dims] as float64, with a clear error for too-short observations."""
        return select_dims(obs, self.position_dims)

    @abstractmethod
    def segment_cost(self, p: np.ndarray, p_next: np.ndarray) -> np.ndarray:
        """Cost (float64, shape p.shape[:-1]) of moving from positions p to p_next in one step,
        hazard-entry penalty included. The oracle uses it as its edge cost."""

    @abstractmethod
    def elevation_at(self, positions: np.ndarray) -> np.ndarray:
        """Terrain height at positions (..., 2)."""

    @abstractmethod
    def hazard_at(self, positions: np.ndarray) -> np.ndarray:
        """Bool (...): whether positions (..., 2) lie inside a hazard region."""

    @abstractmethod
    def potential_at(self, positions: np.ndarray) -> np.ndarray:
        """The conservative part of the cost as a potential (zero for symmetric models)."""

    @abstractmethod
    def describe(self) -> dict[str, Any]:
        """JSON-serialisable parameters; ``build_cost_model(describe())`` rebuilds the model."""

    def cost(self, obs: np.ndarray, action: np.ndarray | None, next_obs: np.ndarray) -> np.ndarray:
        """Step cost (float64, obs.shape[:-1]), vectorised over leading dims: here the
        segment cost of the positions' move. ``action`` is accepted for the common
        signature; no model here charges for it."""
        return self.segment_cost(self.positions(obs), self.positions(next_obs))

    def hazard(self, obs: np.ndarray) -> np.ndarray:
        """Bool (...): whether observations are inside a hazard region."""
        return self.hazard_at(self.positions(obs))

    def step_info(
        self, obs: np.ndarray, action: np.ndarray | None, next_obs: np.ndarray
    ) -> dict[str, np.ndarray]:
        """Per-step quantities stored in relabelled datasets and in the wrapper's info:
        cost (float32, ``cost(obs, action, next_obs)``), hazard and hazard_entry (bool, of
        next_obs), elevation (float32, of next_obs). A hazard entry is a step from outside a
        hazard into one: one violation."""
        p, p_next = self.positions(obs), self.positions(next_obs)
        inside_before, inside_after = self.hazard_at(p), self.hazard_at(p_next)
        return {
            "cost": self.cost(obs, action, next_obs).astype(np.float32),
            "hazard": inside_after,
            "hazard_entry": inside_after & ~inside_before,
            "elevation": self.elevation_at(p_next).astype(np.float32),
        }

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, CostModel):
            return NotImplemented
        a, b = self.describe(), other.describe()
        a.pop("library_version", None)
        b.pop("library_version", None)
        return a == b

    def __hash__(self) -> int:
        return hash(repr(sorted(self.describe().items())))


# --------------------------------------------------------------------------------------------
# The shared direction-dependent rule
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DirectionalCost:
    """The direction-dependent part of a move's cost, shared by all models here: the slope
    rates, the hazard entry/exit penalty and the potential that separates the asymmetric
    model from its symmetric twin (formulas in the module docstring)."""

    w_flat: float
    """Cost per unit moved on flat ground."""
    w_up: float
    """Cost per unit moved uphill on a slope of grade ``grade_ref``."""
    w_down: float
    """Cost per unit moved downhill on a slope of grade ``grade_ref``."""
    grade_ref: float
    """Slope (height per unit) at which w_up / w_down apply."""
    min_rate: float
    """Floor on the movement cost per unit moved."""
    hazard_penalty: float
    """Cost of entering a hazard (symmetric: half on entry, half on exit)."""
    symmetric: bool
    """Direction-independent variant with the same round-trip costs."""

    @classmethod
    def of(cls, config: Any) -> DirectionalCost:
        """The rule's parameters read off a cost config with fields of the same names."""
        return cls(**{f.name: getattr(config, f.name) for f in dataclasses.fields(cls)})

    @property
    def k_up(self) -> float:
        """Extra cost per unit height climbed."""
        return (self.w_up - self.w_flat) / self.grade_ref

    @property
    def k_down(self) -> float:
        """Cost saved per unit height descended."""
        return (self.w_flat - self.w_down) / self.grade_ref

    @property
    def k_sym(self) -> float:
        """The symmetric variant's cost per unit height changed, either way."""
        return (self.k_up - self.k_down) / 2

    @property
    def k_potential(self) -> float:
        """Potential per unit height: k_up - k_potential = k_sym = k_potential - k_down."""
        return (self.k_up + self.k_down) / 2

    def movement(self, length: np.ndarray, dh: np.ndarray) -> np.ndarray:
        """Cost of moving ``length`` while the height changes by ``dh`` (no time, no hazard)."""
        if self.symmetric:
            move = self.w_flat * length + self.k_sym * np.abs(dh)
        else:
            move = (self.w_flat * length + self.k_up * np.maximum(dh, 0.0)
                    - self.k_down * np.maximum(-dh, 0.0))
        return np.maximum(move, self.min_rate * length)

    def hazard_cost(self, inside_before: np.ndarray, inside_after: np.ndarray) -> np.ndarray:
        """P on entering a hazard; the symmetric variant charges P/2 on entry and P/2 on
        exit, so its cost does not depend on direction."""
        if self.symmetric:
            return 0.5 * self.hazard_penalty * (inside_before != inside_after)
        return self.hazard_penalty * (inside_after & ~inside_before)

    def potential(self, height: np.ndarray, inside: np.ndarray) -> np.ndarray:
        """U = k_pot * h + (P/2) * [in hazard], so c_asym - c_sym = U(p') - U(p) where the
        clip does not bind; identically 0 for the symmetric variant."""
        if self.symmetric:
            return np.zeros(np.shape(height))
        return self.k_potential * height + 0.5 * self.hazard_penalty * inside


def in_boxes(xy: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Bool (...): whether positions (..., 2) lie in any (xmin, xmax, ymin, ymax) box
    (half-open: [xmin, xmax) x [ymin, ymax))."""
    out = np.zeros(xy.shape[:-1], dtype=bool)
    for xmin, xmax, ymin, ymax in boxes:
        out = out | ((xy[..., 0] >= xmin) & (xy[..., 0] < xmax)
                     & (xy[..., 1] >= ymin) & (xy[..., 1] < ymax))
    return out


RATE_KEYS = ("w_flat", "w_up", "w_down", "grade_ref", "min_rate", "time_cost", "hazard_penalty")
"""Numeric config keys every model here shares: DirectionalCost's rates plus time_cost."""


def check_rate_params(cfg: Any, extra_finite: Sequence[str] = ()) -> None:
    """Validate the shared numbers of a cost config (RATE_KEYS, plus ``extra_finite`` keys
    that only need to be finite), with messages naming the key."""
    for key in (*RATE_KEYS, *extra_finite):
        v = getattr(cfg, key)
        if not math.isfinite(v):
            raise QPRLError(f"Cost config {key} must be a finite number, got {v!r}.")
    if cfg.time_cost <= 0:
        raise QPRLError(f"Cost config time_cost must be > 0 so every step costs something "
                        f"(shortest paths need it); got {cfg.time_cost}.")
    if cfg.grade_ref <= 0:
        raise QPRLError(f"Cost config grade_ref must be > 0, got {cfg.grade_ref}.")
    if cfg.min_rate < 0 or cfg.hazard_penalty < 0:
        raise QPRLError("Cost config min_rate and hazard_penalty must be >= 0, got "
                        f"{cfg.min_rate} and {cfg.hazard_penalty}.")
    if not 0 < cfg.w_down <= cfg.w_flat <= cfg.w_up:
        raise QPRLError(
            "Cost config weights must satisfy 0 < w_down <= w_flat <= w_up (climbing costs "
            f"more than the flat, descending less); got w_down={cfg.w_down}, "
            f"w_flat={cfg.w_flat}, w_up={cfg.w_up}."
        )
    if cfg.min_rate > cfg.w_flat:
        raise QPRLError(f"Cost config min_rate ({cfg.min_rate}) must not exceed w_flat "
                        f"({cfg.w_flat}); it is a floor for steep descents.")


def check_dims(dims: Sequence[int], key: str) -> None:
    """Observation indices: non-empty, non-negative and distinct."""
    if not dims or any(d < 0 for d in dims) or len(set(dims)) != len(dims):
        raise QPRLError(f"Cost config {key} must be distinct non-negative indices, got "
                        f"{list(dims)}.")


def check_hazard_boxes(boxes: Sequence[Sequence[float]]) -> None:
    """Each box is [xmin, xmax, ymin, ymax] of finite numbers with xmin < xmax, ymin < ymax."""
    for box in boxes:
        if (len(box) != 4 or not all(math.isfinite(v) for v in box)
                or not (box[0] < box[1] and box[2] < box[3])):
            raise QPRLError(f"Hazard box {list(box)} must be [xmin, xmax, ymin, ymax] with "
                            "xmin < xmax and ymin < ymax.")


# --------------------------------------------------------------------------------------------
# Building from configs
# --------------------------------------------------------------------------------------------


def strict_fields(cls: type, data: Mapping[str, Any], where: str,
                  extra: Sequence[str] = ()) -> dict[str, Any]:
    """The keys of ``data`` that are fields of dataclass ``cls``; any other key (but
    ``extra``, which is dropped) is an error naming it and the allowed keys."""
    allowed = [f.name for f in dataclasses.fields(cls)]
    unknown = [k for k in data if k not in allowed and k not in extra]
    if unknown:
        raise QPRLError(
            f"Unknown key {unknown[0]!r} in {where}. Allowed keys: "
            f"{', '.join(sorted([*allowed, *extra]))}."
        )
    return {k: v for k, v in data.items() if k in allowed}


def as_tuple(value: Any, depth: int, key: str) -> Any:
    """Nested lists -> nested tuples of numbers, checking the nesting depth."""
    if depth == 0:
        if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
            raise QPRLError(f"Cost config {key} must contain numbers, got {value!r}.")
        return value
    if isinstance(value, (str, bytes)) or not isinstance(value, (Sequence, np.ndarray)):
        raise QPRLError(f"Cost config {key} must be a list, got {value!r}.")
    return tuple(as_tuple(v, depth - 1, key) for v in value)


def parse_number(value: Any, key: str) -> float:
    """A real number (not a bool) as float, or an error naming the key."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.number)):
        raise QPRLError(f"Cost config {key} must be a number, got {value!r}.")
    return float(value)


def floats(value: Any) -> Any:
    """Nested tuples of numbers -> the same nesting of floats."""
    if isinstance(value, tuple):
        return tuple(floats(v) for v in value)
    return float(value)


def parse_dims(value: Any, key: str) -> tuple[int, ...]:
    """A list of integer observation indices as a tuple of ints."""
    dims = as_tuple(value, 1, key)
    if any(int(d) != d for d in dims):
        raise QPRLError(f"{key} must be integers, got {list(dims)}.")
    return tuple(int(d) for d in dims)


def parse_pair(value: Any, key: str) -> tuple[float, float]:
    """An (x, y) pair of numbers as a tuple of floats."""
    pair = floats(as_tuple(value, 1, key))
    if len(pair) != 2:
        raise QPRLError(f"Cost config {key} must be an (x, y) pair, got {list(pair)}.")
    return pair


def parse_shared_fields(kwargs: dict[str, Any], numbers: Sequence[str],
                        dims: Sequence[str]) -> None:
    """Parse, in place, the config keys the cost models share: the ``numbers`` keys, the
    ``dims`` keys (observation indices), hazard_boxes, symmetric and name."""
    for key in numbers:
        if key in kwargs:
            kwargs[key] = parse_number(kwargs[key], key)
    for key in dims:
        if key in kwargs:
            kwargs[key] = parse_dims(kwargs[key], key)
    if "hazard_boxes" in kwargs:
        kwargs["hazard_boxes"] = floats(as_tuple(kwargs["hazard_boxes"] or [], 2,
                                                 "hazard_boxes"))
    if "symmetric" in kwargs and not isinstance(kwargs["symmetric"], bool):
        raise QPRLError(f"symmetric must be true or false, got {kwargs['symmetric']!r}.")
    if "name" in kwargs and not isinstance(kwargs["name"], str):
        raise QPRLError(f"name must be a string, got {kwargs['name']!r}.")


def load_cost_config(path: str | Path) -> dict[str, Any]:
    """Read a cost config YAML into a dict (errors name the file)."""
    path = Path(path)
    if not path.is_file():
        shipped = Path(__file__).resolve().parent.parent / "datasets" / "costs"
        raise QPRLError(
            f"Cost config {str(path)!r} does not exist. Shipped configs live in "
            f"{shipped} (e.g. umaze-asym.yaml)."
        )
    data = read_yaml(path, "Cost config")
    if not isinstance(data, dict):
        raise QPRLError(f"Cost config {str(path)!r} must hold a mapping of keys, got "
                        f"{type(data).__name__}.")
    return data
