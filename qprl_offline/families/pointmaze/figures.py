"""PointMaze figures of an evaluation: trajectories over the terrain, the oracle's C*, and
the learned Phi and d beside the ground truth, all drawn over the oracle's grid.

Matplotlib runs on the Agg backend (no display needed). Every function writes one PNG
and returns its path.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import colors, patches

from qprl_offline.costs import CostModel
from qprl_offline.errors import QPRLError
from qprl_offline.families.pointmaze.diagnostics import states_at
from qprl_offline.families.pointmaze.geometry import MazeGeometry
from qprl_offline.families.pointmaze.oracle import CostOracle
from qprl_offline.plots import save_figure

WALL_COLOR = "#3b3b3b"
HAZARD_COLOR = "#d62728"
TASK_COLORS = plt.get_cmap("tab10").colors


def _field(oracle: CostOracle, values_at_free: np.ndarray) -> np.ndarray:
    grid = np.full(oracle.shape, np.nan)
    grid[oracle.free] = values_at_free
    return grid


def _draw_walls(ax: Any, geom: MazeGeometry) -> None:
    walls = np.ma.masked_where(geom.maze_map == 0, geom.maze_map)
    ax.imshow(walls, extent=geom.extent(), origin="upper", cmap=colors.ListedColormap(
        [WALL_COLOR]), vmin=0, vmax=1, zorder=3, interpolation="nearest")


def _draw_hazards(ax: Any, cost_model: CostModel, geom: MazeGeometry) -> None:
    cfg = getattr(cost_model, "config", None)
    boxes: list[tuple[float, float, float, float]] = []
    for r, c in getattr(cfg, "hazard_cells", ()) or ():
        x, y = geom.cell_to_xy([r, c])
        h = geom.scaling / 2
        boxes.append((x - h, x + h, y - h, y + h))
    boxes += [tuple(b) for b in getattr(cfg, "hazard_boxes", ()) or ()]
    for k, (x0, x1, y0, y1) in enumerate(boxes):
        ax.add_patch(patches.Rectangle(
            (x0, y0), x1 - x0, y1 - y0, facecolor=HAZARD_COLOR, alpha=0.35, hatch="xx",
            edgecolor=HAZARD_COLOR, lw=1.0, zorder=4, label="hazard" if k == 0 else None,
        ))


def _terrain(ax: Any, oracle: CostOracle, cost_model: CostModel) -> Any:
    xy = oracle.grid_xy.reshape(-1, 2)
    h = cost_model.elevation_at(xy).reshape(oracle.shape)
    geom = oracle.maze
    im = ax.imshow(h, extent=geom.extent(), origin="upper", cmap="terrain", alpha=0.85,
                   interpolation="bilinear", zorder=1)
    if np.ptp(h) > 1e-9:
        ax.contour(oracle.grid_xy[..., 0], oracle.grid_xy[..., 1], h, levels=8,
                   colors="k", linewidths=0.4, alpha=0.35, zorder=2)
    return im


def _finish_axes(ax: Any, geom: MazeGeometry, title: str) -> None:
    x0, x1, y0, y1 = geom.extent()
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_aspect("equal")
    ax.set_title(title, fontsize=10)
    ax.set_xticks([])
    ax.set_yticks([])


def plot_trajectories(
    episodes: Sequence[Any],
    oracle: CostOracle,
    cost_model: CostModel,
    path: str | Path,
    *,
    title: str = "Evaluation trajectories",
    max_per_task: int = 10,
    success_radius: float = 0.45,
    show_optimal: bool = True,
) -> Path:
    """The maze with terrain shading, walls, hazards and trajectories per task: starts as
    circles, goals as stars with their success radius, failures dashed, and each task's
    oracle-optimal path as a thin black line."""
    geom = oracle.maze
    fig, ax = plt.subplots(figsize=(1.0 + 0.9 * geom.cols, 0.6 + 0.9 * geom.rows))
    im = _terrain(ax, oracle, cost_model)
    _draw_walls(ax, geom)
    _draw_hazards(ax, cost_model, geom)
    tasks: list[str] = []
    for e in episodes:
        if e.mode == "task" and e.task not in tasks and e.trajectory is not None:
            tasks.append(e.task)
    rand = [e for e in episodes if e.mode != "task" and e.trajectory is not None]
    for k, e in enumerate(rand):
        ax.plot(e.trajectory[:, 0], e.trajectory[:, 1], color="0.35", lw=0.7, alpha=0.6,
                ls="-" if e.success else "--", zorder=5,
                label=f"random goals ({sum(r.success for r in rand)}/{len(rand)})"
                if k == 0 else None)
        ax.plot(*e.goal_xy, "*", color="0.6", mec="k", ms=7, zorder=6)
    for t_idx, task in enumerate(tasks):
        color = TASK_COLORS[t_idx % len(TASK_COLORS)]
        eps = [e for e in episodes if e.task == task and e.trajectory is not None][:max_per_task]
        wins = sum(e.success for e in eps)
        for k, e in enumerate(eps):
            tr = e.trajectory
            ax.plot(tr[:, 0], tr[:, 1], color=color, lw=1.1, alpha=0.75, zorder=5,
                    ls="-" if e.success else "--",
                    label=f"{task} ({wins}/{len(eps)})" if k == 0 else None)
            ax.plot(*e.start_xy, "o", color=color, mec="k", ms=5, zorder=6)
            ax.plot(*e.goal_xy, "*", color=color, mec="k", ms=11, zorder=6)
        if eps:
            g = eps[0].goal_xy
            ax.add_patch(patches.Circle(g, success_radius, fill=False, ec=color, lw=0.8,
                                        ls=":", zorder=5))
            if show_optimal:
                try:
                    opt = oracle.optimal_path(eps[0].start_xy, eps[0].goal_xy)
                    ax.plot(opt[:, 0], opt[:, 1], color="k", lw=0.8, alpha=0.8, zorder=5,
                            label="optimal (oracle)" if t_idx == 0 else None)
                except QPRLError:
                    pass
    _finish_axes(ax, geom, title)
    fig.colorbar(im, ax=ax, fraction=0.035, pad=0.02, label="elevation h(x, y)")
    if tasks or rand:
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=3, fontsize=8,
                  frameon=False)
    return save_figure(fig, path)


def plot_planned_routes(
    landmarks_xy: np.ndarray,
    routes: Sequence[tuple[str, np.ndarray]],
    oracle: CostOracle,
    cost_model: CostModel,
    path: str | Path,
    *,
    title: str = "Landmarks and planned routes",
) -> Path:
    """The planner's landmarks (grey dots) and, per task, its route of waypoints from the
    start to the goal (coloured) beside the oracle's optimal path (black)."""
    geom = oracle.maze
    fig, ax = plt.subplots(figsize=(1.0 + 0.9 * geom.cols, 0.6 + 0.9 * geom.rows))
    im = _terrain(ax, oracle, cost_model)
    _draw_walls(ax, geom)
    _draw_hazards(ax, cost_model, geom)
    ax.plot(landmarks_xy[:, 0], landmarks_xy[:, 1], ".", color="0.4", ms=1.5, zorder=4,
            label=f"landmarks ({len(landmarks_xy)})")
    for k, (name, route) in enumerate(routes):
        color = TASK_COLORS[k % len(TASK_COLORS)]
        ax.plot(route[:, 0], route[:, 1], "-o", color=color, lw=1.2, ms=3.5, zorder=6,
                label=name)
        ax.plot(*route[-1], "*", color=color, mec="k", ms=11, zorder=7)
        opt = oracle.optimal_path(route[0], route[-1])
        ax.plot(opt[:, 0], opt[:, 1], color="k", lw=0.7, alpha=0.7, zorder=5,
                label="optimal (oracle)" if k == 0 else None)
    _finish_axes(ax, geom, title)
    fig.colorbar(im, ax=ax, fraction=0.035, pad=0.02, label="elevation h(x, y)")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.02), ncol=3, fontsize=8,
              frameon=False)
    return save_figure(fig, path)


def _heat(ax: Any, oracle: CostOracle, grid: np.ndarray, title: str, cmap: str,
          label: str) -> None:
    geom = oracle.maze
    ax.set_facecolor("#e6e6e6")  # free space the ball's centre cannot reach (wall clearance)
    im = ax.imshow(grid, extent=geom.extent(), origin="upper", cmap=cmap,
                   interpolation="nearest", zorder=1)
    _draw_walls(ax, geom)
    _finish_axes(ax, geom, title)
    plt.colorbar(im, ax=ax, fraction=0.04, pad=0.02, label=label)


def plot_potential(
    policy: Any,
    oracle: CostOracle,
    cost_model: CostModel,
    path: str | Path,
    *,
    obs_dim: int,
    spearman: float | None = None,
) -> Path:
    """Learned Phi beside the true potential (or the elevation for a symmetric model)."""
    potential = getattr(policy, "potential", None)
    if not callable(potential):
        raise QPRLError(f"Policy {type(policy).__name__} has no potential(); nothing to plot.")
    dims = list(getattr(cost_model, "position_dims", (0, 1)))
    phi = np.asarray(potential(states_at(policy, oracle.node_xy, obs_dim, dims))).reshape(-1)
    true_pot = cost_model.potential_at(oracle.node_xy)
    label = "true potential"
    if np.ptp(true_pot) < 1e-12:
        true_pot, label = cost_model.elevation_at(oracle.node_xy), "elevation (symmetric model)"
    fig, axes = plt.subplots(1, 2, figsize=(2.0 + 1.6 * oracle.maze.cols, 0.8 + 0.8 *
                                            oracle.maze.rows))
    rho = f" (Spearman {spearman:.2f})" if spearman is not None and math.isfinite(spearman) else ""
    _heat(axes[0], oracle, _field(oracle, phi), f"learned Phi(s){rho}", "viridis", "Phi")
    _draw_hazards(axes[0], cost_model, oracle.maze)
    _heat(axes[1], oracle, _field(oracle, true_pot), label, "viridis", label.split(" (")[0])
    _draw_hazards(axes[1], cost_model, oracle.maze)
    return save_figure(fig, path)


def plot_distance(
    policy: Any,
    oracle: CostOracle,
    cost_model: CostModel,
    goal_xy: Sequence[float],
    path: str | Path,
    *,
    obs_dim: int,
) -> Path:
    """Learned d(., goal) beside the oracle's C*(. -> goal), same colour scale by rank."""
    distance = getattr(policy, "distance", None)
    if not callable(distance):
        raise QPRLError(f"Policy {type(policy).__name__} has no distance(); nothing to plot.")
    dims = list(getattr(cost_model, "position_dims", (0, 1)))
    g = np.asarray(goal_xy, dtype=np.float64)
    goals = np.repeat(g[None], len(oracle.node_xy), axis=0)
    d = np.asarray(distance(states_at(policy, oracle.node_xy, obs_dim, dims), goals)).reshape(-1)
    c_star = oracle.cost_to_goal_map(g)[oracle.free]
    from qprl_offline.metrics import spearman

    rho = spearman(d, c_star)
    fig, axes = plt.subplots(1, 2, figsize=(2.0 + 1.6 * oracle.maze.cols, 0.8 + 0.8 *
                                            oracle.maze.rows))
    _heat(axes[0], oracle, _field(oracle, d), f"learned d(s, goal) (Spearman {rho:.2f})",
          "magma_r", "d")
    _heat(axes[1], oracle, _field(oracle, c_star), "oracle C*(s -> goal)", "magma_r", "C*")
    for ax in axes:
        ax.plot(*g, "*", color="cyan", mec="k", ms=14, zorder=6)
        _draw_hazards(ax, cost_model, oracle.maze)
    return save_figure(fig, path)


def plot_cost_to_goal(
    oracle: CostOracle, cost_model: CostModel, goal_xy: Sequence[float], path: str | Path
) -> Path:
    """The oracle's C*(. -> goal) and C*(goal -> .) side by side: the asymmetry at a glance."""
    g = np.asarray(goal_xy, dtype=np.float64)
    fig, axes = plt.subplots(1, 2, figsize=(2.0 + 1.6 * oracle.maze.cols, 0.8 + 0.8 *
                                            oracle.maze.rows))
    _heat(axes[0], oracle, oracle.cost_to_goal_map(g), "C*(s -> goal)", "magma_r", "C*")
    _heat(axes[1], oracle, oracle.cost_from_start_map(g), "C*(goal -> s)", "magma_r", "C*")
    for ax in axes:
        ax.plot(*g, "*", color="cyan", mec="k", ms=14, zorder=6)
        _draw_hazards(ax, cost_model, oracle.maze)
    return save_figure(fig, path)
