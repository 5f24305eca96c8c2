"""PNG figures every evaluation can have: learning curves from Lightning's CSV logs.

A family's own figures (PointMaze's trajectories over the terrain, learned Phi and d beside
the ground truth) come from its scenario. Matplotlib runs on the Agg backend (no display
needed). Every function writes one PNG and returns its path.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from qprl_offline.errors import QPRLError
from qprl_offline.plots import save_figure

LINE_COLORS = plt.get_cmap("tab10").colors

# ----- learning curves ---------------------------------------------------------------------


_EVAL_ORDER = ("success", "cost_efficiency", "hazard_entries", "lyapunov_break_rate", "cost",
               "episode_length")


def read_metrics_csv(path: str | Path) -> dict[str, tuple[np.ndarray, np.ndarray]]:
    """Lightning CSVLogger metrics.csv -> {metric: (steps, values)}, empty cells skipped."""
    path = Path(path)
    if not path.is_file():
        raise QPRLError(
            f"No training log at {path}. Lightning's CSVLogger writes "
            "<save_dir>/<name>/version_N/metrics.csv; pass that file."
        )
    series: dict[str, tuple[list[float], list[float]]] = {}
    with path.open(newline="") as fh:
        reader = csv.DictReader(fh)
        if not reader.fieldnames or "step" not in reader.fieldnames:
            raise QPRLError(f"{path} has no 'step' column; is it a Lightning CSVLogger file?")
        for row in reader:
            try:
                step = float(row["step"])
            except (TypeError, ValueError):
                continue
            for key, value in row.items():
                if key in ("step", "epoch") or value in (None, ""):
                    continue
                try:
                    v = float(value)
                except ValueError:
                    continue
                xs, ys = series.setdefault(key, ([], []))
                xs.append(step)
                ys.append(v)
    return {k: (np.asarray(x), np.asarray(y)) for k, (x, y) in series.items()}


def _smooth(y: np.ndarray, window: int) -> np.ndarray:
    if window <= 1 or len(y) < window:
        return y
    kernel = np.ones(window) / window
    pad = np.concatenate([np.full(window - 1, y[0]), y])
    return np.convolve(pad, kernel, mode="valid")


def plot_learning_curves(
    metrics_csv: str | Path,
    path: str | Path,
    *,
    max_lines_per_panel: int = 6,
    smooth: int = 5,
) -> Path:
    """One panel per metric namespace (critic/, actor/, lagrange/, eval/, ...), each metric
    a line against the gradient step (lightly smoothed; raw values faint behind)."""
    series = read_metrics_csv(metrics_csv)
    if not series:
        raise QPRLError(f"{metrics_csv} holds no logged values to plot.")
    groups: dict[str, list[str]] = {}
    for key in sorted(series):
        if key.startswith("eval/"):  # each eval metric on its own axes: scales differ
            groups[key] = [key]
            continue
        ns = key.split("/")[0] if "/" in key else "other"
        groups.setdefault(ns, []).append(key)
    first = [f"eval/{m}" for m in _EVAL_ORDER]
    order = sorted(groups, key=lambda g: (
        first.index(g) if g in first else len(first) + (0 if g.startswith("eval/") else 1), g))
    cols = min(3, len(order))
    rows = math.ceil(len(order) / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(4.6 * cols, 3.2 * rows), squeeze=False)
    for ax, ns in zip(axes.flat, order, strict=False):
        keys = groups[ns][:max_lines_per_panel]
        for k_idx, key in enumerate(keys):
            x, y = series[key]
            color = LINE_COLORS[k_idx % len(LINE_COLORS)]
            w = smooth if len(y) > 4 * smooth else 1
            if w > 1:
                ax.plot(x, y, color=color, alpha=0.2, lw=0.8)
            ax.plot(x, _smooth(y, w), color=color, lw=1.5, label=key.split("/", 1)[-1],
                    marker="o" if len(y) < 30 else None, ms=3)
        ax.set_title(ns, fontsize=10)
        ax.set_xlabel("step")
        ax.grid(alpha=0.3)
        if len(keys) > 1:
            ax.legend(fontsize=7, frameon=False)
        ys = np.concatenate([series[k][1] for k in keys])
        pos = ys[np.isfinite(ys)]
        if pos.size and pos.min() > 0 and pos.max() / max(pos.min(), 1e-12) > 1e3:
            ax.set_yscale("log")
    for ax in list(axes.flat)[len(order):]:
        ax.axis("off")
    fig.suptitle("Learning curves", fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)
