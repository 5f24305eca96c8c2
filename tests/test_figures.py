"""Figures are written as real, decodable PNGs of a sensible size."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from helpers_data import COSTS
from PIL import Image

from qprl_offline.errors import QPRLError
from qprl_offline.evaluation import figures as eval_figures
from qprl_offline.evaluation.context import build_context
from qprl_offline.evaluation.evaluator import evaluate
from qprl_offline.families.pointmaze import figures
from qprl_offline.families.pointmaze.oracle import CostOracle
from qprl_offline.families.protocols import load_protocol
from qprl_offline.families.registry import load_cost_model

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs

PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
COST = load_cost_model(COSTS / "medium-asym.yaml")  # hills and hazard cells: every layer drawn


def assert_png(path: Path, min_side: int = 300) -> None:
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE and len(data) > 5_000
    with Image.open(path) as img:
        img.verify()
    with Image.open(path) as img:
        w, h = img.size
        assert min(w, h) >= min_side
        # Not a blank canvas: many distinct colours (terrain shading, trajectories).
        assert len(img.convert("RGB").getcolors(maxcolors=1 << 20) or []) > 50


class Probe:
    def __init__(self, oracle: CostOracle) -> None:
        self.oracle = oracle

    def potential(self, observation: np.ndarray) -> np.ndarray:
        return COST.potential_at(observation[:, :2])

    def distance(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        return self.oracle.paired(observation[:, :2], desired_goal)


def test_maze_heatmap_and_curve_figures_are_valid_pngs(tmp_path: Path) -> None:
    proto = load_protocol("pointmaze-medium").with_overrides(
        episodes_per_task=1, random_goals=1, max_episode_steps=150
    )
    context = build_context(proto, COST)
    oracle = context.scenario.oracle
    expert = context.scenario.expert()
    res = evaluate(expert, context, num_envs=1, diagnostics=False)
    goal = context.scenario.geometry.cell_to_xy(proto.tasks[0].goal)
    paths = [
        figures.plot_trajectories(res.episodes, oracle, COST, tmp_path / "traj.png"),
        figures.plot_potential(Probe(oracle), oracle, COST, tmp_path / "phi.png", obs_dim=4),
        figures.plot_distance(Probe(oracle), oracle, COST, goal, tmp_path / "d.png", obs_dim=4),
        figures.plot_cost_to_goal(oracle, COST, goal, tmp_path / "cstar.png"),
    ]
    log = tmp_path / "metrics.csv"  # Lightning CSVLogger layout: sparse rows, step column
    lines = ["critic/d_mean,epoch,eval/success,lagrange/local,step"]
    for step in range(0, 200, 10):
        lines.append(f"{1 + np.exp(-step / 50):.4f},0,,{0.1 * step:.3f},{step}")
        if step % 50 == 0:
            lines.append(f",0,{min(1.0, step / 150):.2f},,{step}")
    log.write_text("\n".join(lines) + "\n")
    paths.append(eval_figures.plot_learning_curves(log, tmp_path / "curves.png"))
    for p in paths:
        assert_png(p)
    series = eval_figures.read_metrics_csv(log)
    assert len(series["eval/success"][0]) == 4 and len(series["critic/d_mean"][0]) == 20


def test_bad_logs_and_policies_are_refused(tmp_path: Path) -> None:
    with pytest.raises(QPRLError, match="No training log"):
        eval_figures.plot_learning_curves(tmp_path / "missing.csv", tmp_path / "x.png")
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n")
    with pytest.raises(QPRLError, match="'step'"):
        eval_figures.read_metrics_csv(bad)
    oracle = CostOracle(COST.geometry, COST)
    with pytest.raises(QPRLError, match="no potential"):
        figures.plot_potential(object(), oracle, COST, tmp_path / "p.png", obs_dim=4)
