"""Test-time planning over a learned distance: waypoints on a graph of dataset states.

Flat goal-conditioned actors reach goals a few cells away reliably but not across a large
maze. A learned distance ranks far pairs well, so a route over *near* pairs, which it also
gets right, carries the actor across (search on the replay buffer, Eysenbach et al. 2019;
test-time graph search over a frozen agent's distance, TTGS). A learned quasimetric is the
right edge weight: directed, and the triangle inequality holds by construction.

- **Landmarks.** ``PlannerConfig.landmarks`` dataset states, seeded, uniform or spread by
  farthest-point sampling over their goal values; their goal codes are encoded once.
- **Graph.** ``W[i, j] = d(w_i, w_j)`` in cost units, computed blockwise; an edge longer than
  ``reach`` costs ``edge_penalty`` times more per unit beyond it, so routes are carried by
  short, trustworthy edges. Where two landmarks lie on one logged trajectory in order, within
  reach of each other, the observed cost between them is an edge too (it bounds the true
  cost from above). An edge that a two-edge path through a near neighbour undercuts is left
  out of the search (no cheapest route uses it; ``prune_through``).
- **Hazards.** With ``avoid_hazards`` (and the cost model's hazard test) landmarks inside a
  hazard are left out and an edge whose straight segment between its two states crosses one
  is cut (the first edge from the current state and the last one into the goal too, and the
  controller is not sent straight for a goal across one), so routes go around hazard
  regions; a goal only reachable through one falls back to the goal itself.
- **Data support.** With ``data_support`` an edge whose straight segment leaves the places the
  logged goal values cover (an occupancy grid of that cell size) is cut the same way: a
  wall holds no data, so a learned distance that cuts through one offers a route that no
  controller can follow.
- **Acting.** Per goal, one Dijkstra gives every landmark's cost to the goal ``D`` and its next
  hop. The route from the state enters the graph where its penalised first edge plus ``D`` is
  cheapest and follows the next hops as far as the controller can reach alone (and at least
  past the landmarks already reached); the waypoint never
  moves back to a landmark with a higher ``D`` (forward progress), and once the goal itself
  is within reach the actor heads straight for it (with ``straight_when_clear``, as soon as
  nothing blocks the straight way, however far). The low-level controller is the model's
  own actor, or any goal policy (``controller=``).
- **Cost.** Each landmark state and each observation is encoded once (a state's code serves
  at either end of ``d``), and a waypoint choice computes ``d(s, w)`` only for landmarks whose
  lower bound ``d(a, w) - d(a, s)`` through a nearby anchor ``a`` (triangle inequality, ``d(a,
  w)`` from the distance matrix) could still beat the best route found: the same choice as
  computing all of them, for tens of landmarks instead of thousands (``bound``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Hashable, Mapping, Set
from dataclasses import dataclass
from typing import Any

import numpy as np
import torch
from scipy.ndimage import binary_dilation
from scipy.sparse import csr_matrix, diags
from scipy.sparse import vstack as sparse_vstack
from scipy.sparse.csgraph import dijkstra
from scipy.spatial import cKDTree

from qprl_offline.costs import CostModel
from qprl_offline.data.goal_sampler import FlatTransitions, lift_goals
from qprl_offline.errors import QPRLError

SAMPLINGS = ("farthest", "uniform")


@dataclass(frozen=True)
class PlannerConfig:
    """How landmarks are chosen and how routes over them are searched."""

    landmarks: int = 2000
    """Dataset states in the graph (TTGS uses 4,000)."""
    sampling: str = "farthest"
    """'farthest' (farthest-point over goal values from a 10x uniform pool: even coverage)
    or 'uniform' (dataset states uniformly: dense where the data is)."""
    reach: float = 2.0
    """Learned distance (cost units) the low-level controller is trusted to cover alone:
    waypoints are picked within it, and the goal is pursued directly once inside it."""
    reach_steps: int | None = None
    """Set ``reach`` from the data instead: the median learned distance between logged states
    this many steps apart on one trajectory. A reach in steps means the same for every
    learner, where a reach in the model's own units does not (QRL's d overestimates short
    distances more than QPRL's)."""
    edge_penalty: float = 10.0
    """Extra cost per unit of an edge's length beyond ``reach``."""
    arrive: float = 0.25
    """A landmark within ``arrive * reach`` counts as reached: the route moves past it."""
    update_every: int = 4
    """Control steps between waypoint choices (each costs a distance to every landmark); the
    goal's own distance is checked on every step, and so is arrival at the waypoint."""
    give_up_after: int | None = None
    """Control steps after which a waypoint not yet reached is dropped from the goal's route
    for the rest of the episode (the controller cannot get there, e.g. a learned distance
    that cuts through a wall); None: three times ``reach_steps``, or 100 without it."""
    seed: int = 0
    """Seed of the landmark draw."""
    block: int = 16
    """Landmark rows per block of the distance matrix: small blocks keep each pass of the
    quasimetric in cache (2,000 landmarks on PointMaze Large: 4.6 s of distances at 16 rows
    against 8.6 s at 64, one thread, at commit c6ef5d5; ``scripts/bench_planner.py --block
    64`` beside a default run measures it)."""
    max_edge: float = math.inf
    """Edges longer than this many reaches may be left out of the search graph (their penalty
    makes them a last resort: at 2, 11x the reach at the default penalty), which speeds up
    each plan (Medium, 2,000 landmarks: 81 ms with every edge, 56 ms at 1.5) at the price of
    slightly different routes; inf keeps every edge (the exact search) ..."""
    keep_nearest: int = 8
    """... unless they are among a landmark's this many cheapest edges (connectivity)."""
    avoid_hazards: bool = False
    """Leave out landmarks inside hazards and cut edges that cross one (needs the hazard test
    of the data's cost model)."""
    straight_when_clear: bool = False
    """Head straight for the goal, however far, whenever the straight segment from the state
    to it is clear (no hazard with ``avoid_hazards``, never off the data with
    ``data_support``): waypoints only where the straight way is blocked. For a controller
    that reaches goals across the whole space on its own (FetchPush's table, where every
    flat learner solves the open pushes), so routing costs nothing where it is not needed;
    not for a maze, whose walls only ``data_support`` sees, and coarsely."""
    break_loops: bool = False
    """Discrete controllers in a deterministic env: a greedy controller that comes back to a
    state with the same target repeats the same cycle forever (a bump into a wall is the
    shortest one: GridWorld seed 2 pushed into one wall for 380 steps; behind a shield that
    blocks a hazard move, two cells swapped back and forth). Per episode, remember the moves
    taken from each (state, target) and the moves seen to change nothing (bumps: walls, for
    every target), and hand the controller's best move not yet tried; when every move has
    been, start that state's record afresh."""
    data_support: float | None = None
    """Cut edges whose straight segment passes where the data never was: a grid of this cell
    size (goal units) over the logged goal values, each cell with data widened by one cell;
    a segment point in no such cell blocks the edge, as a hazard does (the first edge from
    the state, and the last into the goal, too). A learned distance can cut through a wall
    (PointMaze Giant: a dead-end start whose waypoints lay two cells away behind its wall);
    the data never does. The cell sets how far off the data a point may lie (one to three
    cells): on PointMaze 0.2 blocks a wall's middle, and 0.1 also closes corners the ball
    rounds. None: no test. Goal spaces of up to 3 dimensions."""
    hazard_checks: int = 8
    """Points per edge at which the straight segment is tested for a hazard (and for the
    data's support)."""
    bound: bool = True
    """Choose each waypoint by branch and bound: the triangle inequality through a nearby
    landmark ``a`` bounds ``d(s, w) >= d(a, w) - d(a, s)`` from the distance matrix already
    built, and the learned distance is computed only for landmarks whose bound could still
    beat the best route found (tens of 2,000). The choice is the same as computing it for
    every landmark wherever ``d`` obeys the triangle inequality, which QPRL's and QRL's heads
    do by construction; False computes every one (for a distance that does not)."""
    prune_through: int = 16
    """Leave out of the search graph every edge ``i -> j`` that a two-edge path through one
    of ``i``'s this many cheapest neighbours undercuts: no cheapest route uses it, so the
    costs to the goal stay exact while Dijkstra runs over a small share of the edges (0 keeps
    every edge)."""

    def __post_init__(self) -> None:
        if self.sampling not in SAMPLINGS:
            raise QPRLError(f"Planner sampling {self.sampling!r} must be one of {SAMPLINGS}.")
        if self.landmarks < 2 or self.block < 1 or self.update_every < 1:
            raise QPRLError(f"Planner needs landmarks >= 2, block >= 1 and update_every >= 1, "
                            f"got {self.landmarks}, {self.block} and {self.update_every}.")
        if not (self.max_edge > 1 and self.keep_nearest >= 0 and self.prune_through >= 0):
            raise QPRLError(f"Planner max_edge must be > 1 (reaches), keep_nearest and "
                            f"prune_through >= 0, got {self.max_edge}, {self.keep_nearest} "
                            f"and {self.prune_through}.")
        if self.give_up_after is not None and self.give_up_after < 1:
            raise QPRLError(f"Planner give_up_after must be >= 1 step, got {self.give_up_after}.")
        if self.reach_steps is not None and self.reach_steps < 1:
            raise QPRLError(f"Planner reach_steps must be >= 1, got {self.reach_steps}.")
        if not (self.reach > 0 and self.edge_penalty >= 0):
            raise QPRLError(f"Planner reach must be > 0 and edge_penalty >= 0, got "
                            f"{self.reach} and {self.edge_penalty}.")
        if self.data_support is not None and not self.data_support > 0:
            raise QPRLError(f"Planner data_support is a grid cell size and must be > 0, got "
                            f"{self.data_support}.")
        if self.straight_when_clear and not (self.avoid_hazards or self.data_support):
            raise QPRLError("Planner straight_when_clear goes straight wherever the segment to "
                            "the goal is clear, and without avoid_hazards or data_support "
                            "nothing is ever blocked, so no waypoint would be handed out; add "
                            "one of them, or leave straight_when_clear off.")


def penalised(d: np.ndarray, reach: float, penalty: float) -> np.ndarray:
    """``d + penalty * max(d - reach, 0)``: long edges stay usable, but only as a last resort."""
    return d + penalty * np.maximum(d - reach, 0.0)


def reach_from_data(model: Any, transitions: FlatTransitions, goal_dims: np.ndarray,
                    goal_template: np.ndarray, steps: int, seed: int,
                    pairs: int = 2000) -> float:
    """The median learned distance from a logged state to the one ``steps`` later on the same
    trajectory (``pairs`` such pairs, seeded): a reach in the model's units that covers that
    many steps of the data."""
    rng = np.random.default_rng(seed)
    start = transitions.valid_indices[rng.integers(transitions.valid_indices.size, size=pairs)]
    end = np.minimum(start + steps, transitions.trajectory_end[start])
    keep = end - start == steps
    if not keep.any():
        raise QPRLError(f"reach_steps {steps} is longer than every logged trajectory; use fewer "
                        "steps.")
    start, end = start[keep], end[keep]
    values = (transitions.achieved_goals if transitions.achieved_goals is not None
              else transitions.observations[:, goal_dims])
    goals = lift_goals(np.asarray(values[end], dtype=np.float32),
                       np.asarray(goal_template, dtype=np.float32), np.asarray(goal_dims))
    d = np.asarray(model.distance(transitions.observations[start], goals)).reshape(-1)
    return float(max(np.median(d), 1e-6))


def candidate_edges(weights: np.ndarray, config: PlannerConfig,
                    rows: np.ndarray | None = None) -> np.ndarray:
    """(len(rows), n) bool: the edges out of ``rows`` (default: every landmark) that the search
    may use before pruning: finite, no longer than ``max_edge`` reaches unless among the
    row's ``keep_nearest`` cheapest (connectivity), and no self-loops."""
    n = len(weights)
    rows = np.arange(n) if rows is None else np.asarray(rows, dtype=np.int64)
    w = weights[rows]
    finite = np.isfinite(w)
    bound = penalised(np.asarray(config.max_edge * config.reach), config.reach,
                      config.edge_penalty)
    keep = finite & (w <= bound)
    k = min(config.keep_nearest, n - 1)
    if k > 0:
        nearest = np.argpartition(np.where(finite, w, np.inf), k, axis=1)[:, :k + 1]
        at = np.repeat(np.arange(len(rows)), nearest.shape[1])
        keep[at, nearest.ravel()] |= finite[at, nearest.ravel()]
    keep[np.arange(len(rows)), rows] = False
    return keep


def _reversed_csr(weights: np.ndarray, sources: np.ndarray, targets: np.ndarray
                  ) -> csr_matrix:
    """(n, n + 1) CSR of the edges ``sources[i] -> targets[i]`` reversed (row j holds the
    edges into landmark j; column n is left for a plan's goal node). Stored zeros would read
    as no edge, so real edges stay above 0."""
    n = len(weights)
    return csr_matrix((np.maximum(weights[sources, targets], 1e-9), (targets, sources)),
                      shape=(n, n + 1))


def _sparse_reversed(weights: np.ndarray, config: PlannerConfig
                     ) -> tuple[csr_matrix, np.ndarray | None]:
    """The reversed search graph (``_reversed_csr``) of the candidate edges less the dominated
    ones, and the witnesses of the pruning: each landmark's ``prune_through`` cheapest
    neighbours (None without pruning)."""
    keep = candidate_edges(weights, config)
    witnesses = None
    if config.prune_through > 0:
        kept = np.where(keep, weights, np.inf)
        np.fill_diagonal(kept, 0.0)
        witnesses = near_neighbours(kept, config.prune_through)
        keep &= ~dominated_edges(kept, config.prune_through, witnesses)
    return _reversed_csr(weights, *np.nonzero(keep)), witnesses


def near_neighbours(weights: np.ndarray, k: int) -> np.ndarray:
    """(n, min(k, n - 1)) each landmark's ``k`` cheapest out-neighbours (itself excluded)."""
    n = len(weights)
    k = min(k, n - 1)
    if k < 1:
        return np.empty((n, 0), dtype=np.int64)
    others = weights.copy()
    np.fill_diagonal(others, np.inf)  # a landmark is not its own neighbour
    return np.argpartition(others, k - 1, axis=1)[:, :k]


def dominated_edges(weights: np.ndarray, through: int,
                    near: np.ndarray | None = None) -> np.ndarray:
    """(n, n) bool: edges ``i -> j`` undercut by ``i -> k -> j`` for one of ``i``'s
    ``through`` cheapest neighbours ``k`` (``near``, from ``near_neighbours`` unless given;
    by more than rounding). Each such path's edges are cheaper than the edge it replaces, so
    dropping every dominated edge at once keeps every shortest-path cost (``weights``:
    non-negative, zero diagonal, inf for no edge)."""
    n = len(weights)
    near = near_neighbours(weights, through) if near is None else near
    out = np.zeros((n, n), dtype=bool)
    k = near.shape[1]
    if k < 1:
        return out
    rows = max(1, (1 << 21) // (k * n))  # (rows, k, n): ~16 MB of float64 per pass
    for lo in range(0, n, rows):
        hop = near[lo:lo + rows]
        first = np.take_along_axis(weights[lo:lo + rows], hop, axis=1)
        two = (first[:, :, None] + weights[hop]).min(axis=1)
        out[lo:lo + rows] = two < weights[lo:lo + rows] * (1.0 - 1e-9)
    return out


class DataSupport:
    """Where the logged goal values lie, as an occupancy grid: ``support(points)`` is True for
    a point in a grid cell with data or next to one. Bounded to 3 goal dimensions, where the
    grid stays small (PointMaze Giant at 0.1: 140 x 100 cells)."""

    def __init__(self, values: np.ndarray, cell: float) -> None:
        values = np.asarray(values, dtype=np.float64)
        if values.ndim != 2 or not 1 <= values.shape[1] <= 3:
            raise QPRLError(f"data_support needs goal values of 1 to 3 dimensions, got shape "
                            f"{values.shape}; plan without data_support.")
        self.cell = float(cell)
        self.low = values.min(axis=0) - self.cell  # a spare cell below for the widening
        index = self._index(values)
        grid = np.zeros(index.max(axis=0) + 2, dtype=bool)  # and one above
        grid[tuple(index.T)] = True
        self.grid = binary_dilation(grid, structure=np.ones((3,) * values.shape[1], dtype=bool))

    def _index(self, points: np.ndarray) -> np.ndarray:
        return np.floor((points - self.low) / self.cell).astype(np.int64)

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """(...,) bool for (..., goal_dim) points."""
        index = self._index(np.asarray(points, dtype=np.float64))
        inside = ((index >= 0) & (index < self.grid.shape)).all(axis=-1)
        out = np.zeros(index.shape[:-1], dtype=bool)
        out[inside] = self.grid[tuple(index[inside].T)]
        return out


def hazard_crossings(sources: np.ndarray, targets: np.ndarray, hazard: Any, checks: int,
                     block: int) -> np.ndarray:
    """(len(sources), len(targets)) bool: whether the straight segment from source i to target
    j passes through a hazard (any point ``hazard`` flags), tested at ``checks`` evenly spaced
    interior points."""
    out = np.zeros((len(sources), len(targets)), dtype=bool)
    for lo in range(0, len(sources), block):
        points = segment_points(sources[lo:lo + block, None], targets[None], checks)
        out[lo:lo + block] = np.asarray(hazard(points), dtype=bool).any(-1)
    return out


def segment_points(a: np.ndarray, b: np.ndarray, checks: int) -> np.ndarray:
    """(..., checks, dim): ``checks`` evenly spaced interior points of each segment a -> b
    (a and b broadcast against each other)."""
    fractions = (np.arange(1, checks + 1) / (checks + 1)).astype(np.float32)[:, None]
    a, b = a[..., None, :], b[..., None, :]
    return a + fractions * (b - a)


def sample_landmarks(transitions: FlatTransitions, goal_values: np.ndarray, count: int,
                     sampling: str, seed: int) -> np.ndarray:
    """State indices of at most ``count`` landmarks (seeded): uniform, or farthest-point over
    the goal values of a uniform pool ten times larger; never two with the same goal value
    (a grid has fewer cells than landmarks asked for, and a copy of a landmark would survive
    its being dropped from a route)."""
    rng = np.random.default_rng(seed)
    n = transitions.num_states
    if sampling == "uniform" or count >= n:
        return _distinct(np.sort(rng.choice(n, size=min(count, n), replace=False)), goal_values)
    pool = rng.choice(n, size=min(n, 10 * count), replace=False)
    # One contiguous column per goal dimension and in-place arithmetic: the loop runs
    # ``count`` times over the whole pool, and this is ~8x faster than a row-major einsum.
    columns = [np.ascontiguousarray(goal_values[pool, j], dtype=np.float64)
               for j in range(goal_values.shape[1])]
    scratch, fresh = np.empty(pool.size), np.empty(pool.size)

    def squared_gap(k: int, out: np.ndarray) -> np.ndarray:  # squared: the same argmax
        out.fill(0.0)
        for column in columns:
            np.subtract(column, column[k], out=scratch)
            np.multiply(scratch, scratch, out=scratch)
            out += scratch
        return out

    chosen = [int(rng.integers(pool.size))]
    gap = squared_gap(chosen[0], np.empty(pool.size))
    for _ in range(count - 1):
        nxt = int(gap.argmax())
        if gap[nxt] <= 0.0:  # every value of the pool is a landmark already
            break
        chosen.append(nxt)
        np.minimum(gap, squared_gap(nxt, fresh), out=gap)
    return _distinct(np.sort(pool[chosen]), goal_values)


def _distinct(indices: np.ndarray, goal_values: np.ndarray) -> np.ndarray:
    """``indices`` less those whose goal value an earlier one has."""
    _, first = np.unique(np.asarray(goal_values[indices]), axis=0, return_index=True)
    return indices[np.sort(first)]


class LandmarkGraph:
    """Landmark states, their goal codes and the penalised directed edge weights."""

    def __init__(self, model: Any, transitions: FlatTransitions, goal_dims: np.ndarray,
                 goal_template: np.ndarray, config: PlannerConfig,
                 hazards: CostModel | None = None) -> None:
        for name in ("goal_codes", "distances_between_codes"):
            if not callable(getattr(model, name, None)):
                raise QPRLError(
                    f"The planner needs a learned distance, but {type(model).__name__} has no "
                    f"{name}(); plan with a QPRL or QRL model (any low-level controller "
                    "may follow its route)."
                )
        start = time.perf_counter()
        self.config = config
        self.model = model
        values = (transitions.achieved_goals if transitions.achieved_goals is not None
                  else transitions.observations[:, goal_dims])
        self.indices = sample_landmarks(transitions, values, config.landmarks,
                                        config.sampling, config.seed)
        sampled = time.perf_counter()
        self.states = transitions.observations[self.indices]
        self.goal_values = np.asarray(values[self.indices], dtype=np.float32)
        self.goal_dims = np.asarray(goal_dims)
        self.goal_template = np.asarray(goal_template, dtype=np.float32)
        self.codes = model.goal_codes(lift_goals(self.goal_values, self.goal_template,
                                                 self.goal_dims))
        """Each landmark's code as a goal (its goal value lifted to a state)."""
        self.state_codes = model.goal_codes(self.states)
        """Each landmark state's own code, where routes into the goal start."""
        n = len(self.indices)
        d = self.distances_from(self.state_codes)
        self.distance = d
        measured = time.perf_counter()
        weights = penalised(np.maximum(d, 0.0), config.reach, config.edge_penalty)
        weights = np.minimum(weights, self._logged_costs(transitions))
        self.unsafe = np.zeros(n, dtype=bool)
        """Landmarks inside a hazard (left out of routes with ``avoid_hazards``)."""
        self.hazards: CostModel | None = None
        """The cost model whose hazards routes avoid (``avoid_hazards``), else None."""
        self.support = (DataSupport(values, config.data_support)
                        if config.data_support is not None else None)
        """Where the data has been (``data_support``), else None."""
        if config.avoid_hazards:
            if hazards is None:
                raise QPRLError("avoid_hazards needs the cost model's hazard test; this "
                                "checkpoint's data carries no cost model with hazards.")
            self.hazards = hazards
            self.unsafe = np.asarray(hazards.hazard(self.states), dtype=bool)
            weights[self.unsafe, :] = np.inf
            weights[:, self.unsafe] = np.inf
        # A segment test reads only the hazards' position dims and (with data support) the
        # goal dims: segments are interpolated in those alone, not in the whole state.
        read = [*(hazards.position_dims if self.hazards is not None else ()),
                *(self.goal_dims if self.support is not None else ())]
        self._checked_dims = np.unique(np.asarray(read, dtype=np.int64))
        if self.hazards is not None or self.support is not None:
            weights[self.crossings(self.states, self.states)] = np.inf
        np.fill_diagonal(weights, 0.0)
        self.weights = weights
        # The graph reversed for Dijkstra from the goal, sparse: an edge longer than
        # ``max_edge`` times the reach (penalised ~30x) is dropped unless it is among its
        # landmark's ``keep_nearest`` cheapest, which keeps the graph connected. Each plan
        # adds a goal node (index n) as one more row. Edges that a cheaper two-edge path
        # through one of the landmark's ``witnesses`` undercuts are left out too
        # (``prune_through``); a plan that leaves landmarks out restores what it needs
        # (``reversed_without``).
        self.reversed, self.witnesses = _sparse_reversed(weights, config)
        self._tree: cKDTree | None = None
        done = time.perf_counter()
        self.build_seconds = done - start
        self.stage_seconds = {"landmarks": sampled - start, "distances": measured - sampled,
                              "edges": done - measured}
        """Where the build went: sampling landmarks, the distance matrix, and the edges
        (logged costs, hazard cuts, the sparse graph)."""

    def nearest(self, goal_values: np.ndarray) -> np.ndarray:
        """The landmark nearest each goal value (Euclidean, a k-d tree built on first use)."""
        if self._tree is None:
            self._tree = cKDTree(self.goal_values)
        return np.atleast_1d(self._tree.query(goal_values)[1]).astype(np.int64)

    def reversed_without(self, without: Set[int]) -> csr_matrix:
        """The reversed search graph for a plan that leaves the landmarks ``without`` out
        (they keep their edges here; ``plan`` cuts them). An edge pruned through a dropped
        witness may be needed now, so the edges out of every landmark with a dropped witness
        are restored; every other pruned edge still has a strictly cheaper two-edge path
        through a landmark that stays, so the costs stay exact (by induction on the edge
        weight). A few dozen landmarks' edges instead of the whole unpruned graph."""
        if self.witnesses is None or not without:
            return self.reversed
        n = len(self)
        dropped = np.zeros(n, dtype=bool)
        dropped[list(without)] = True
        rows = np.flatnonzero(dropped[self.witnesses].any(axis=1) & ~dropped)
        if not rows.size:
            return self.reversed
        local, targets = np.nonzero(candidate_edges(self.weights, self.config, rows))
        restored = _reversed_csr(self.weights, rows[local], targets)
        others = np.ones(n + 1)
        others[rows] = 0.0  # the pruned out-edges of ``rows`` give way to all of theirs
        return (self.reversed @ diags(others) + restored).tocsr()

    def distances_from(self, sources: Any) -> np.ndarray:
        """(len(sources), landmarks) learned d from each coded state (``goal_codes``) to
        every landmark, ``block`` states at a time."""
        block = self.config.block
        out = np.empty((len(sources), len(self.indices)), dtype=np.float64)
        for lo in range(0, len(sources), block):
            out[lo:lo + block] = self.model.distances_between_codes(sources[lo:lo + block],
                                                                    self.codes)
        return out

    def crossings(self, sources: np.ndarray, targets: np.ndarray, paired: bool = False
                  ) -> np.ndarray:
        """(len(sources), len(targets)) bool, or (N,) for N aligned pairs with ``paired``:
        straight segments between states that pass through a hazard (``avoid_hazards``) or
        where the data never was (``data_support``); all False without either."""
        shape = len(sources) if paired else (len(sources), len(targets))
        if self.hazards is None and self.support is None:
            return np.zeros(shape, dtype=bool)
        sources, targets = sources[:, self._checked_dims], targets[:, self._checked_dims]
        if paired:
            return self._blocked(segment_points(
                sources, targets, self.config.hazard_checks)).any(-1)
        return hazard_crossings(sources, targets, self._blocked, self.config.hazard_checks,
                                self.config.block)

    def _blocked(self, points: np.ndarray) -> np.ndarray:
        """(...,) bool for (..., len(checked dims)) points: inside a hazard, or off the data."""
        def columns(dims: Any) -> np.ndarray:
            return points[..., np.searchsorted(self._checked_dims, dims)]

        out = np.zeros(points.shape[:-1], dtype=bool)
        if self.hazards is not None:
            out |= np.asarray(self.hazards.hazard_at(
                columns(self.hazards.position_dims).astype(np.float64)), dtype=bool)
        if self.support is not None:
            out |= ~self.support(columns(self.goal_dims))
        return out

    def _logged_costs(self, transitions: FlatTransitions) -> np.ndarray:
        """Observed cost i -> j where landmark j lies later on landmark i's own trajectory."""
        idx = self.indices
        traj = transitions.trajectory_index[idx]
        later = (traj[:, None] == traj[None, :]) & (idx[None, :] > idx[:, None])
        cum = transitions.cum_costs[idx]
        observed = np.where(later, cum[None, :] - cum[:, None], np.inf)
        # Only short ones: the controller follows waypoints within reach, not a long logged
        # detour, and a cheap long edge would make a waypoint the route cannot leave.
        return np.where(observed <= self.config.reach, observed, np.inf)

    def __len__(self) -> int:
        return len(self.indices)


def _concat(parts: list[Any]) -> Any:
    """Codes one after another (torch tensors, or numpy arrays from a numpy distance)."""
    return np.concatenate(parts) if isinstance(parts[0], np.ndarray) else torch.cat(parts)


class _DueDistances:
    """``max(d(s, w), 0)`` from the states choosing a waypoint now to the landmarks their
    choices ask about: computed on first use (NaN until then), every row's asks in one call of
    the distance head; a first edge across a hazard, or off the data, is no edge (inf)."""

    def __init__(self, graph: LandmarkGraph, observations: np.ndarray, sources: Any) -> None:
        self.graph = graph
        self.observations = observations
        self.sources = sources
        """The states' codes (``goal_codes``), row by row."""
        self.values = np.full((len(observations), len(graph)), np.nan)
        self.computed = np.zeros(len(observations), dtype=np.int64)
        """Landmarks whose distance the head computed, per row."""

    def fill(self) -> None:
        """Every row's distance to every landmark (the unbounded choice)."""
        g = self.graph
        self.values = np.maximum(g.distances_from(self.sources), 0.0)
        self.values[g.crossings(self.observations, g.states)] = np.inf
        self.computed[:] = len(g)

    def ask(self, wanted: Mapping[int, np.ndarray]) -> None:
        """Compute what the rows want (landmark indices per row) and do not have yet, as
        aligned (state, landmark) pairs in one call."""
        rows, ids = [], []
        for i, want in wanted.items():
            want = np.unique(want)
            want = want[np.isnan(self.values[i, want])]
            rows.append(np.full(want.size, i))
            ids.append(want)
        rows, ids = np.concatenate(rows), np.concatenate(ids)
        if not ids.size:
            return
        g = self.graph
        d = np.maximum(np.asarray(g.model.distances_between_codes(
            self.sources[rows], g.codes[ids], paired=True), dtype=np.float64), 0.0)
        d[g.crossings(self.observations[rows], g.states[ids], paired=True)] = np.inf
        self.values[rows, ids] = d
        np.add.at(self.computed, rows, 1)

    def at(self, row: int, landmark: int) -> float:
        if np.isnan(self.values[row, landmark]):
            self.ask({row: np.array([landmark])})
        return float(self.values[row, landmark])


def cheapest_entries(distances: _DueDistances, lower: np.ndarray, cost_to_goal: np.ndarray,
                     reach: float, penalty: float, chunk: int = 64,
                     also: Mapping[int, np.ndarray] | None = None) -> list[int | None]:
    """Per row, ``argmin_w penalised(d(s, w)) + D(w)`` (lowest index on ties; None: no finite
    route), asking ``distances`` only about landmarks whose ``lower`` bound on ``d(s, w)``
    could still match the row's best total so far, ``chunk`` per row per call, cheapest bound
    first (with the landmarks ``also`` lists per row in the first call). Every landmark as
    cheap as the best has its bound there too, so the answer is the exhaustive one."""
    bound = penalised(np.maximum(lower, 0.0), reach, penalty) + cost_to_goal
    order = np.argsort(bound, axis=1)  # the order only sets which chunk asks first
    best = np.full(len(bound), np.inf)
    active = list(range(len(bound)))
    for lo in range(0, bound.shape[1], chunk):
        wanted = {}
        for i in active:
            ids = order[i, lo:lo + chunk]
            ids = ids[np.isfinite(bound[i, ids]) & (bound[i, ids] <= best[i])]  # a prefix
            if ids.size:
                wanted[i] = ids
        if not wanted:
            break
        if lo == 0 and also:
            none = np.empty(0, dtype=np.int64)
            distances.ask({i: np.concatenate([wanted.get(i, none), also.get(i, none)])
                           for i in set(wanted) | set(also)})
        else:
            distances.ask(wanted)
        for i, ids in wanted.items():
            total = penalised(distances.values[i, ids], reach, penalty) + cost_to_goal[i, ids]
            best[i] = min(best[i], float(total.min()))
        active = list(wanted)
    total = penalised(distances.values, reach, penalty) + cost_to_goal  # NaN: not computed
    return [int(np.flatnonzero(total[i] == best[i])[0]) if np.isfinite(best[i]) else None
            for i in range(len(best))]


@dataclass(frozen=True)
class _Plan:
    """One goal's plan: each landmark's cost to the goal and next hop (one Dijkstra)."""

    cost_to_goal: np.ndarray
    next_hop: np.ndarray
    """Each landmark's next landmark on its cheapest route (-1: the goal itself is next)."""
    reachable: bool


@dataclass
class _Route:
    """One episode's progress along its goal's plan (episodes of one goal run side by side
    from different starts, so each sub-env keeps its own)."""

    key: Hashable
    plan: _Plan
    waypoint: int | None = None
    """The landmark currently headed for (None: the goal itself)."""
    direct: bool = False
    """The goal came within reach (or in clear sight, ``straight_when_clear``): no more
    waypoints."""
    reachable: bool = True
    age: int = 0
    """Control steps since the waypoint was chosen."""
    heading_for: int = 0
    """Control steps since the route last switched to this waypoint."""
    dropped: set[int] = dataclasses.field(default_factory=set)
    last_move: tuple[bytes, int] | None = None
    """The observation (bytes) the last discrete move was chosen in, and that move."""
    bumps: dict[bytes, set[int]] = dataclasses.field(default_factory=dict)
    """Moves seen to leave an observation unchanged this episode (``break_loops``)."""
    tried: dict[tuple[bytes, bytes], set[int]] = dataclasses.field(default_factory=dict)
    """Moves already taken from an observation towards a target (``break_loops``)."""
    """Waypoints given up on (not reached in ``give_up_after`` steps), left out of ``plan``."""

    @property
    def cost_to_goal(self) -> np.ndarray:
        return self.plan.cost_to_goal

    @property
    def next_hop(self) -> np.ndarray:
        return self.plan.next_hop


class PlannedPolicy:
    """A goal policy that follows waypoints planned over the model's learned distance.

    ``PlannedPolicy(model, dm)`` plans with ``model`` (QPRL, QRL) over the training states of
    the data module ``dm`` and acts with the model's own actor; ``controller=`` swaps in another
    goal policy (GCBC, say) as the low-level controller. Desired goals keep their identity per
    episode, so each goal is planned once; the progress along the plan is kept per row of the
    observation batch (a sub-env of the evaluator's vector env), and ``begin_episodes``
    (called by the evaluator when sub-envs reset) starts those rows afresh. ``hazards`` (the
    evaluation's cost model) lets ``avoid_hazards`` route around its hazard regions.
    """

    def __init__(self, model: Any, dm: Any, config: PlannerConfig | None = None, *,
                 controller: Any | None = None, hazards: CostModel | None = None) -> None:
        self.config = config or PlannerConfig()
        transitions = getattr(dm, "train_transitions", None)
        if transitions is None:
            raise QPRLError("PlannedPolicy needs a data module (GoalDataModule) whose training "
                            "states become the landmarks.")
        if self.config.reach_steps is not None:
            self.config = dataclasses.replace(self.config, reach=reach_from_data(
                model, transitions, np.asarray(dm.goal_dims), np.asarray(dm.goal_template),
                self.config.reach_steps, self.config.seed))
        self.graph = LandmarkGraph(model, transitions, np.asarray(dm.goal_dims),
                                   np.asarray(dm.goal_template), self.config, hazards=hazards)
        self.model = model
        self.controller = controller if controller is not None else model
        spec = getattr(self.controller, "spec", None) or getattr(model, "spec", {})
        self.obs_dim = int(spec.get("obs_dim", transitions.obs_dim))
        self.action_dim = int(spec.get("action_dim", transitions.action_dim))
        self.action_space = getattr(self.controller, "action_space", None)
        """The controller's (a shield around the planner encodes its discrete actions)."""
        self.goal_dim = int(len(self.graph.goal_dims))
        self.name = f"{type(model).__name__} + planner"
        self.plans: dict[Hashable, _Plan] = {}
        self._codes_for: tuple[Hashable, ...] | None = None
        self._codes: Any = None
        self.routes: dict[int, _Route] = {}
        """Progress per row of the batches ``act`` is called with (the evaluator's sub-envs)."""
        self.stats = {"plans": 0, "plan_s": 0.0, "act_calls": 0, "act_s": 0.0,
                      "controller_s": 0.0, "waypoint_switches": 0, "unreachable": 0,
                      "waypoints_dropped": 0, "choices": 0, "distances": 0, "bumps": 0,
                      "loops_broken": 0}

    # ----- planning ---------------------------------------------------------------------

    def _key(self, goal: np.ndarray) -> Hashable:
        return tuple(np.asarray(goal, dtype=np.float32).tolist())

    def plan(self, desired_goal: np.ndarray, without: Set[int] = frozenset()) -> _Plan:
        """Each landmark's cost to ``desired_goal``: one Dijkstra on the reversed graph, with
        the landmarks ``without`` left out."""
        start = time.perf_counter()
        g = self.graph
        goal_state = lift_goals(np.asarray(desired_goal)[None], g.goal_template, g.goal_dims)
        last = penalised(np.maximum(g.model.distances_between_codes(
            g.state_codes, g.model.goal_codes(goal_state))[:, 0], 0.0), self.config.reach,
            self.config.edge_penalty)
        n = len(g)
        last = np.where(g.unsafe | g.crossings(g.states, goal_state)[:, 0], np.inf, last)
        keep = np.flatnonzero(np.isfinite(last))
        goal_row = csr_matrix((np.maximum(last[keep], 1e-9), (np.zeros_like(keep), keep)),
                              shape=(1, n + 1))  # goal <- landmark, reversed
        graph = sparse_vstack([g.reversed_without(without), goal_row], format="csr")
        if without:
            kept = np.ones(n + 1)
            kept[list(without)] = 0.0
            graph = (diags(kept) @ graph @ diags(kept)).tocsr()
            graph.eliminate_zeros()
        cost, pred = dijkstra(graph, directed=True, indices=n, return_predecessors=True)
        # Predecessors towards the goal node in the reversed graph are next hops forwards.
        hops = np.where(pred[:n] == n, -1, pred[:n])
        self.stats["plans"] += 1
        self.stats["plan_s"] += time.perf_counter() - start
        plan = _Plan(cost_to_goal=cost[:n], next_hop=hops,
                     reachable=bool(np.isfinite(cost[:n]).any()))
        self.stats["unreachable"] += int(not plan.reachable)
        return plan

    def begin_episodes(self, desired_goals: np.ndarray, rows: np.ndarray | None = None) -> None:
        """Start episodes afresh: the given ``rows`` of later batches (sub-envs), or, without
        ``rows``, every row now heading for one of ``desired_goals``."""
        if rows is not None:
            for row in np.atleast_1d(rows):
                self.routes.pop(int(row), None)
            return
        keys = {self._key(goal) for goal in np.atleast_2d(desired_goals)}
        for row in [r for r, route in self.routes.items() if route.key in keys]:
            del self.routes[row]

    def _batch_goal_codes(self, key: tuple[Hashable, ...], goal_states: np.ndarray) -> Any:
        """The goal codes of a batch of desired goals (``key``: their keys, row by row),
        encoded once while the batch's goals stay the same (an evaluation's goals change only
        when an episode ends)."""
        if self._codes_for != key:
            self._codes_for, self._codes = key, self.model.goal_codes(goal_states)
        return self._codes

    def waypoints(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        """(N, goal_dim) goals to hand the controller: a landmark's, or the goal itself."""
        obs = np.atleast_2d(np.asarray(observation, dtype=np.float32))
        goals = np.atleast_2d(np.asarray(desired_goal, dtype=np.float32))
        g, reach = self.graph, self.config.reach
        goal_states = lift_goals(goals, g.goal_template, g.goal_dims)
        keys = tuple(self._key(goal) for goal in goals)
        sources = self.model.goal_codes(obs)  # each state encoded once per control step
        # Each row's route so far, where it still heads for the same goal.
        prior = [r if (r := self.routes.get(b)) is not None and r.key == key else None
                 for b, key in enumerate(keys)]
        d_goal, d_mark, anchored = self._step_distances(obs, sources, prior, keys, goal_states)
        routes = []
        for b, key in enumerate(keys):
            route = prior[b]
            if route is None:
                if key not in self.plans:
                    self.plans[key] = self.plan(goals[b])
                plan = self.plans[key]
                route = self.routes[b] = _Route(key=key, plan=plan, reachable=plan.reachable)
            # Straight for the goal once it is within reach (or at once, where the straight
            # way is enough), unless a hazard lies in between.
            route.direct = route.direct or (
                (d_goal[b] <= reach or self.config.straight_when_clear)
                and not g.crossings(obs[b:b + 1], goal_states[b:b + 1])[0, 0])
            routes.append(route)
        out = goals.copy()
        # A waypoint reached is left at once, not at the next scheduled choice: a controller
        # asked to reach the state it is in does something arbitrary, and on a grid it
        # stepped off and back in step with the schedule (GridWorld: every episode).
        heading = [b for b, r in enumerate(routes) if not r.direct and r.reachable
                   and r.waypoint is not None]
        arrive = self.config.arrive * reach  # a landmark this near counts as reached
        arrived = {b for b in heading if d_mark[b] <= arrive}
        patience = self.config.give_up_after or (
            3 * self.config.reach_steps if self.config.reach_steps else 100)
        for b in heading:
            route = routes[b]
            route.heading_for += 1
            if b not in arrived and route.heading_for > patience:
                route.dropped.add(int(route.waypoint))
                route.plan = self.plan(goals[b], route.dropped)  # routes round it from now on
                route.waypoint = None
                self.stats["waypoints_dropped"] += 1
        due = [b for b, r in enumerate(routes) if not r.direct and r.reachable
               and (r.waypoint is None or r.age + 1 >= self.config.update_every
                    or b in arrived)]
        d_land = _DueDistances(g, obs[due], sources[due])  # d(s, w), computed as asked
        entries = self._entries(d_land, due, routes, anchored) if due else []
        if any(e is not None for e in entries):  # the next hops and the current waypoint
            d_land.ask({i: np.asarray(self._hops(routes[b], e, 16) + (
                [routes[b].waypoint] if routes[b].waypoint is not None else []))
                for i, (b, e) in enumerate(zip(due, entries, strict=True)) if e is not None})
        row_of = {b: i for i, b in enumerate(due)}
        for b, route in enumerate(routes):
            if route.direct or not route.reachable:
                continue
            if b not in row_of:
                route.age += 1
                out[b] = g.goal_values[route.waypoint]
                continue
            i, best = row_of[b], entries[row_of[b]]
            if best is None:  # no route from here: head for the goal itself
                route.reachable = False
                self.stats["unreachable"] += 1
                continue
            # Enter the route where it is cheapest from here, then follow it as far as the
            # controller can reach alone, and at least past the landmarks already reached
            # (never on to a landmark that a hazard separates from here).
            while (nxt := int(route.next_hop[best])) >= 0 and np.isfinite(d_land.at(i, nxt)) \
                    and (d_land.at(i, best) <= arrive or d_land.at(i, nxt) <= reach):
                best = nxt
            if route.next_hop[best] < 0 and d_land.at(i, best) <= arrive:
                route.direct = True  # the route's last landmark is reached: the goal is next
                continue
            current = route.waypoint
            if current is not None and route.cost_to_goal[best] > route.cost_to_goal[current] \
                    and d_land.at(i, current) > arrive:
                best = current  # keep going: never back to a landmark farther from the goal
            if best != current:
                self.stats["waypoint_switches"] += 1
                route.heading_for = 0
            route.waypoint, route.age = best, 0
            out[b] = g.goal_values[best]
        self.stats["choices"] += len(due)
        self.stats["distances"] += int(d_land.computed.sum())
        return out

    def _step_distances(self, obs: np.ndarray, sources: Any, prior: list[_Route | None],
                        keys: tuple[Hashable, ...], goal_states: np.ndarray
                        ) -> tuple[np.ndarray, dict[int, float], dict[int, tuple[list[int],
                                                                                np.ndarray]]]:
        """Every distance a control step needs before its choices, in one call of the head:
        each state to its goal; to its waypoint, where it has one (arrival); and, with
        ``bound``, from each anchor of a row that may choose to the row's state. Anchors (any
        landmark is a sound one; near ones bound tightly) are the nearest by goal value and
        the current waypoint."""
        g = self.graph
        marked = [b for b, r in enumerate(prior) if r is not None and r.waypoint is not None
                  and not r.direct and r.reachable]
        anchors: dict[int, list[int]] = {}
        if self.config.bound:
            may_choose = [b for b, r in enumerate(prior)
                          if r is None or (not r.direct and r.reachable)]
            near_by = g.nearest(obs[may_choose][:, g.goal_dims])
            for b, near in zip(may_choose, near_by, strict=True):
                current = prior[b].waypoint if prior[b] is not None else None
                anchors[b] = [int(near)] + ([current] if current not in (None, near) else [])
        flat = np.asarray([a for row in anchors.values() for a in row], dtype=np.int64)
        owners = [b for b, row in anchors.items() for _ in row]
        marks = np.asarray([prior[b].waypoint for b in marked], dtype=np.int64)
        d = np.asarray(self.model.distances_between_codes(
            _concat([sources, sources[marked], g.state_codes[flat]]),
            _concat([self._batch_goal_codes(keys, goal_states), g.codes[marks],
                     sources[owners]]), paired=True), dtype=np.float64)
        n, h = len(obs), len(marked)
        d_mark = dict(zip(marked, d[n:n + h].tolist(), strict=True))
        back, k = {}, n + h
        for b, row in anchors.items():
            back[b] = (row, d[k:k + len(row)])
            k += len(row)
        return d[:n], d_mark, back

    def _entries(self, d_land: _DueDistances, due: list[int], routes: list[_Route],
                 anchored: Mapping[int, tuple[list[int], np.ndarray]]) -> list[int | None]:
        """Where each row choosing a waypoint now enters its route (``cheapest_entries``),
        bounded below through its anchor landmarks ``a``: ``d(s, w) >= d(a, w) - d(a, s)``
        by the triangle inequality, with ``d(a, w)`` read from the graph's distance matrix
        and ``d(a, s)`` in ``anchored``. Without ``bound`` every distance is computed and is
        its own bound."""
        g = self.graph
        cost = np.stack([routes[b].cost_to_goal for b in due])
        args = (self.config.reach, self.config.edge_penalty)
        if not self.config.bound:
            d_land.fill()
            return cheapest_entries(d_land, d_land.values, cost, *args)
        # The current route onwards is what the choice mostly ends up asking about.
        ahead = {i: np.asarray(self._hops(routes[b], routes[b].waypoint, 16))
                 for i, b in enumerate(due) if routes[b].waypoint is not None}
        lower = np.empty_like(cost)
        for i, b in enumerate(due):
            mine, back = anchored[b]
            back = back[:, None]
            # an anchor that cannot reach s bounds nothing
            through = np.full((len(mine), len(g)), -np.inf)
            np.subtract(g.distance[mine], back, out=through, where=np.isfinite(back))
            slack = 1e-3 * (1.0 + np.abs(np.nan_to_num(g.distance[mine], posinf=0.0)))
            lower[i] = (through - slack).max(0)  # slack: float32 rounding in d
        return cheapest_entries(d_land, lower, cost, *args, also=ahead)

    @staticmethod
    def _hops(route: _Route, start: int, count: int) -> list[int]:
        """``start`` and up to ``count`` landmarks after it along the route."""
        hops = [start]
        while len(hops) <= count and (nxt := int(route.next_hop[hops[-1]])) >= 0:
            hops.append(nxt)
        return hops

    # ----- acting -----------------------------------------------------------------------

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return self._control(observation, desired_goal, preferences=False)

    def action_preferences(self, observation: np.ndarray, desired_goal: np.ndarray
                           ) -> np.ndarray:
        """The controller's distribution over discrete actions towards this step's waypoints
        (moves ``break_loops`` rules out set to -1): a step of the route like ``act`` (call one of
        the two per step), so that a shield replacing the greedy move takes the controller's
        next choice for the same waypoint."""
        return self._control(observation, desired_goal, preferences=True)

    def _control(self, observation: np.ndarray, desired_goal: np.ndarray, *,
                 preferences: bool) -> np.ndarray:
        start = time.perf_counter()
        single = np.asarray(observation).ndim == 1
        targets = self.waypoints(observation, desired_goal)
        obs = np.atleast_2d(np.asarray(observation, dtype=np.float32))
        control = time.perf_counter()
        if self.config.break_loops and getattr(self.action_space, "discrete", False):
            ranked = self._break_loops(obs, targets, np.asarray(
                self.controller.action_preferences(obs, targets), dtype=np.float64))
            out = ranked if preferences else ranked.argmax(1)
        elif preferences:
            out = np.asarray(self.controller.action_preferences(obs, targets))
        else:
            out = np.asarray(self.controller.act(obs, targets))
        done = time.perf_counter()
        self.stats["act_calls"] += 1
        self.stats["act_s"] += done - start
        self.stats["controller_s"] += done - control
        return out[0] if single else out

    def _break_loops(self, obs: np.ndarray, targets: np.ndarray, prefs: np.ndarray
                     ) -> np.ndarray:
        """``prefs`` (N, n) with the moves each row has ruled out at -1: its bumps from this
        observation, and the moves it already took from here towards the same target."""
        prefs = prefs.copy()
        for b in range(len(obs)):
            route, here = self.routes[b], obs[b].tobytes()
            if route.last_move is not None and route.last_move[0] == here:
                route.bumps.setdefault(here, set()).add(route.last_move[1])
                self.stats["bumps"] += 1
            bumps = route.bumps.get(here, set())
            tried = route.tried.setdefault((here, targets[b].tobytes()), set())
            if tried - bumps:
                self.stats["loops_broken"] += 1  # back where it was, heading the same way
            if not set(range(prefs.shape[1])) - bumps - tried:
                tried.clear()
            prefs[b, sorted(bumps | tried)] = -1.0
            move = int(prefs[b].argmax())
            tried.add(move)
            route.last_move = (here, move)
        return prefs

    def summary(self) -> Mapping[str, float]:
        """Graph size, build time, plans made, and per act() call the time in all
        (``act_ms``), the controller's share (``controller_ms``) and what the planner adds on
        top of the controller (``overhead_ms``, plans included); ``distances_per_choice``:
        landmarks whose learned distance a waypoint choice computed (all of them without
        ``bound``)."""
        calls = max(self.stats["act_calls"], 1)
        planning = self.stats["act_s"] - self.stats["controller_s"]
        return {"landmarks": float(len(self.graph)),
                "reach": float(self.config.reach),
                "build_s": self.graph.build_seconds,
                "plans": float(self.stats["plans"]),
                "plan_ms": 1000 * self.stats["plan_s"] / max(self.stats["plans"], 1),
                "act_ms": 1000 * self.stats["act_s"] / calls,
                "controller_ms": 1000 * self.stats["controller_s"] / calls,
                "overhead_ms": 1000 * planning / calls,
                "distances_per_choice": self.stats["distances"] / max(self.stats["choices"], 1),
                "waypoint_switches": float(self.stats["waypoint_switches"]),
                "waypoints_dropped": float(self.stats["waypoints_dropped"]),
                "bumps": float(self.stats["bumps"]),
                "loops_broken": float(self.stats["loops_broken"]),
                "unreachable_goals": float(self.stats["unreachable"])}
