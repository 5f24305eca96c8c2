"""qprl-offline: offline goal-conditioned RL under asymmetric traversal costs.

The heavy classes load on first use, so ``qprl --help`` and the dataset tools
do not pay for importing torch and Lightning.
"""

from __future__ import annotations

import importlib
from typing import Any

from qprl_offline.version import __version__

_LAZY = {
    "GoalDataModule": "qprl_offline.data.datamodule",
    "GoalBatch": "qprl_offline.data.batch",
    "QPRL": "qprl_offline.learners.qprl",
    "QPRLConfig": "qprl_offline.learners.qprl",
    "build_cost_model": "qprl_offline.costs",
    "load_cost_model": "qprl_offline.costs",
    "MazeGeometry": "qprl_offline.families.pointmaze.geometry",
    "make_env": "qprl_offline.families.envs",
}

__all__ = ["__version__", *_LAZY]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'qprl_offline' has no attribute {name!r}")
