"""Lightning's own DDP on CPU (gloo, 2 processes) through `qprl fit`: the ranks hold one model
(equal parameters, dual multipliers included, checked every few steps by RankConsistency)
while drawing different batches, rank 0 writes the checkpoints, and a DDP checkpoint resumes
in one process and the other way round."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
import torch
import yaml

pytestmark = pytest.mark.integration  # builds a dataset, launches training processes

sys.path.insert(0, str(Path(__file__).parent))
from helpers_data import build_tiny_pointmaze  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
TINY = {"latent_dim": 16, "encoder_hidden": [32], "transition_hidden": [32],
        "potential_hidden": [32], "head_dim": 16, "head_components": 4, "head_hidden": [32],
        "actor_hidden": [32]}


def fit(args: list[str], cwd: Path, root: Path) -> None:
    env = {**os.environ, "MINARI_DATASETS_PATH": str(root), "OMP_NUM_THREADS": "1"}
    # `python -m qprl_offline.cli`: Lightning's DDP launcher starts rank 1 by re-running the
    # command line it finds in sys.argv.
    done = subprocess.run([sys.executable, "-m", "qprl_offline.cli", "fit", *args], cwd=cwd,
                          env=env, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]


def test_two_gloo_processes_train_one_model(tmp_path: Path, minari_root: Path) -> None:
    build_tiny_pointmaze(steps=2000, seed=0)
    cfg = yaml.safe_load((REPO / "trainers" / "qprl-pointmaze-umaze.yaml").read_text())
    cfg["model"]["init_args"]["network"] = TINY
    cfg["data"]["batch_size"] = 32
    cfg["trainer"].update(enable_progress_bar=False, log_every_n_steps=2)
    cfg["trainer"]["logger"] = [cfg["trainer"]["logger"][0]]  # CSV only
    cfg["trainer"]["callbacks"].append({
        "class_path": "qprl_offline.learners.rank_check.RankConsistency",
        "init_args": {"every_n_steps": 2, "report": str(tmp_path / "ranks.json")}})
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(cfg))
    ddp = ["--trainer.strategy", "ddp", "--trainer.devices", "2", "--trainer.accelerator", "cpu"]
    fit(["--config", str(config), "--trainer.max_steps", "6", *ddp], tmp_path, minari_root)
    report = json.loads((tmp_path / "ranks.json").read_text())
    assert report["world_size"] == 2 and len(report["checks"]) == 4  # steps 2, 4, 6 and the end
    for check in report["checks"]:
        a, b = check["parameters"]
        assert a == pytest.approx(b, rel=1e-12, abs=1e-9)
        assert check["last_batch"][0] != check["last_batch"][1]
    last = tmp_path / "runs" / "qprl-pointmaze-umaze" / "checkpoints" / "last.ckpt"
    payload = torch.load(last, map_location="cpu", weights_only=True)
    assert payload["global_step"] == 6
    assert not list(last.parent.glob("*.tmp-*"))
    # A DDP checkpoint resumes in one process, and a one-process checkpoint under DDP.
    fit(["--config", str(config), "--trainer.max_steps", "8", "--ckpt_path", "last"],
        tmp_path, minari_root)
    assert torch.load(last, map_location="cpu", weights_only=True)["global_step"] == 8
    fit(["--config", str(config), "--trainer.max_steps", "10", "--ckpt_path", "last", *ddp],
        tmp_path, minari_root)
    assert torch.load(last, map_location="cpu", weights_only=True)["global_step"] == 10
    report = json.loads((tmp_path / "ranks.json").read_text())
    assert report["world_size"] == 2
    a, b = report["checks"][-1]["parameters"]
    assert a == pytest.approx(b, rel=1e-12, abs=1e-9)


def test_rank_consistency_stops_a_run_whose_ranks_disagree() -> None:
    from types import SimpleNamespace

    from qprl_offline.errors import QPRLError
    from qprl_offline.learners.rank_check import RankConsistency, parameter_checksum

    layer = torch.nn.Linear(3, 2)
    base = parameter_checksum(layer)
    with torch.no_grad():
        layer.weight[0, 0] += 1.0
    assert parameter_checksum(layer) != base

    class TwoRanks(torch.nn.Module):
        """A module whose all_gather shows what two ranks would send (the second one given)."""

        def __init__(self, other: torch.Tensor) -> None:
            super().__init__()
            self.layer, self.other = torch.nn.Linear(3, 2), other

        @property
        def device(self) -> torch.device:
            return torch.device("cpu")

        def all_gather(self, local: torch.Tensor) -> torch.Tensor:
            return torch.stack([local, self.other])

    trainer = SimpleNamespace(global_step=5, world_size=2)
    check = RankConsistency()
    same = TwoRanks(torch.zeros(2, dtype=torch.float64))
    same.other = torch.tensor([parameter_checksum(same), 1.0], dtype=torch.float64)
    check._last_batch = 2.0
    check._check(trainer, same)  # equal weights, different batches: fine
    drifted = TwoRanks(torch.tensor([parameter_checksum(same) + 1.0, 1.0], dtype=torch.float64))
    drifted.load_state_dict(same.state_dict())
    with pytest.raises(QPRLError, match="ranks hold different weights"):
        check._check(trainer, drifted)
    shared = TwoRanks(torch.tensor([parameter_checksum(same), 2.0], dtype=torch.float64))
    shared.load_state_dict(same.state_dict())
    with pytest.raises(QPRLError, match="same batch"):
        check._check(trainer, shared)
