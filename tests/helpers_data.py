"""Build tiny real datasets quickly, for any test that needs one (import from tests).

Everything here goes through the same code as ``qprl dataset build``: real MuJoCo
collection with the scripted expert, real Minari files under the test's
MINARI_DATASETS_PATH (set by conftest's autouse fixture).
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from pathlib import Path

from qprl_offline.data.collect import build_dataset
from qprl_offline.data.recipes import REPO_ROOT, parse_recipe

COSTS = REPO_ROOT / "datasets" / "costs"


def relabelled_id(dataset_id: str, cost_path: str | Path) -> str:
    """``qprl/pointmaze-umaze-v0`` + ``umaze-asym.yaml`` -> ``qprl/pointmaze-umaze-asym-v0``."""
    variant = Path(cost_path).stem.rsplit("-", 1)[-1]
    return re.sub(r"-(v\d+)$", rf"-{variant}-\1", dataset_id)


def build_tiny_pointmaze(
    dataset_id: str = "qprl/pointmaze-umaze-v0",
    steps: int = 3000,
    seed: int = 0,
    relabel_cost: str | Path | Sequence[str | Path] | None = "datasets/costs/umaze-asym.yaml",
    maze_map: str | list[list[int]] = "umaze",
    num_workers: int = 1,
    max_episode_steps: int = 1000,
) -> list[str]:
    """Build a small PointMaze dataset (and relabel it); returns [raw id, relabelled ids...].

    ``relabel_cost`` is one cost config path or several (relative to the repo root), or
    None for the raw dataset only; each output id comes from :func:`relabelled_id`.
    ``num_workers=1`` collects in-process (no process start-up), which is fastest for tests.
    """
    costs: list[str | Path]
    if relabel_cost is None:
        costs = []
    elif isinstance(relabel_cost, (str, Path)):
        costs = [relabel_cost]
    else:
        costs = list(relabel_cost)
    recipe = parse_recipe(
        {
            "dataset_id": dataset_id,
            "maze_map": maze_map,
            "total_steps": steps,
            "max_episode_steps": max_episode_steps,
            "seed": seed,
            "num_workers": num_workers,
            "relabel": [{"cost": str(c), "dataset_id": relabelled_id(dataset_id, c)}
                        for c in costs],
        },
        base=REPO_ROOT,
    )
    result = build_dataset(recipe, progress=False)
    return [result["dataset_id"], *result["relabelled"]]


def build_tiny_fetchpush(
    dataset_id: str = "qprl/fetchpush-v0",
    steps: int = 2000,
    seed: int = 0,
    relabel_cost: str | Path | None = "datasets/costs/fetchpush-asym.yaml",
) -> list[str]:
    """Build a small FetchPush dataset with the scripted push expert (one worker, in-process)
    and relabel it; returns [raw id, relabelled id...]."""
    costs = [] if relabel_cost is None else [relabel_cost]
    recipe = parse_recipe(
        {
            "dataset_id": dataset_id,
            "family": "fetchpush",
            "total_steps": steps,
            "seed": seed,
            "num_workers": 1,
            "relabel": [{"cost": str(c), "dataset_id": relabelled_id(dataset_id, c)}
                        for c in costs],
        },
        base=REPO_ROOT,
    )
    result = build_dataset(recipe, progress=False)
    return [result["dataset_id"], *result["relabelled"]]
