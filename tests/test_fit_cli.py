"""`qprl fit`: YAML config, dotted overrides, --print_config, resume, and clear config errors."""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import pytest
import torch
import yaml

from qprl_offline.cli import main as qprl_main
from qprl_offline.learners.qprl import config_from_dict

pytestmark = pytest.mark.integration  # MuJoCo envs, datasets, training or CLI runs

sys.path.insert(0, str(Path(__file__).parent))
from helpers_data import build_tiny_pointmaze  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
SHIPPED = sorted((REPO / "trainers").glob("qprl-pointmaze-*.yaml"))


@pytest.fixture(scope="module")
def tiny_root(tmp_path_factory: pytest.TempPathFactory) -> Path:
    root = tmp_path_factory.mktemp("minari")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("MINARI_DATASETS_PATH", str(root))
        build_tiny_pointmaze(steps=1500, seed=1, relabel_cost=[
            "datasets/costs/umaze-asym.yaml", "datasets/costs/umaze-sym.yaml"])
    return root


@pytest.fixture
def config(tiny_root: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The shipped UMaze config, shrunk to a few steps and pointed at tmp_path."""
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tiny_root))
    monkeypatch.chdir(tmp_path)  # the shipped config writes under runs/ relative to cwd
    cfg = yaml.safe_load((REPO / "trainers" / "qprl-pointmaze-umaze.yaml").read_text())
    cfg["trainer"].update(max_steps=6, log_every_n_steps=2, enable_progress_bar=False)
    for cb in cfg["trainer"]["callbacks"]:
        if cb["class_path"].endswith("ModelCheckpoint"):
            cb["init_args"]["every_n_train_steps"] = 3
    cfg["model"]["init_args"]["network"] = {
        "latent_dim": 16,
        "encoder_hidden": [32],
        "transition_hidden": [32],
        "potential_hidden": [32],
        "head_dim": 16,
        "head_components": 4,
        "head_hidden": [32],
        "actor_hidden": [32],
    }
    cfg["data"]["batch_size"] = 32
    path = tmp_path / "tiny.yaml"
    path.write_text(yaml.safe_dump(cfg))
    return path


def test_shipped_configs_parse_and_name_existing_datasets_ids() -> None:
    assert {p.name for p in SHIPPED} >= {
        "qprl-pointmaze-umaze.yaml",
        "qprl-pointmaze-medium.yaml",
        "qprl-pointmaze-large.yaml",
        "qprl-pointmaze-giant.yaml",
    }
    for path in SHIPPED:
        cfg = yaml.safe_load(path.read_text())
        assert cfg["data"]["dataset_id"].startswith("qprl/pointmaze-")
        assert cfg["model"]["class_path"] == "qprl_offline.learners.qprl.QPRL"
        config_from_dict(cfg["model"]["init_args"])  # every model key is a real config field


def test_fit_trains_logs_checkpoints_and_resumes(config: Path, tmp_path: Path) -> None:
    args = ["fit", "--config", str(config), "--model.init_args.critic.epsilon=0.2"]
    assert qprl_main([*args, "--model.critic.push_offset=400"]) == 0
    run = tmp_path / "runs" / "qprl-pointmaze-umaze"
    last = run / "checkpoints" / "last.ckpt"
    payload = torch.load(last, map_location="cpu", weights_only=True)
    assert payload["global_step"] == 6
    assert payload["hyper_parameters"]["critic"]["epsilon"] == 0.2  # the dotted overrides,
    assert payload["hyper_parameters"]["critic"]["push_offset"] == 400  # with or without init_args
    assert payload["qprl"]["library_version"]
    metrics = list(csv.DictReader(open(next(run.glob("csv/version_*/metrics.csv")))))
    assert any(row.get("critic/push") for row in metrics)
    assert next(run.glob("csv/version_*/config.yaml")).is_file()
    assert next(run.glob("tb/version_*/events.out.tfevents.*")).is_file()

    # Resume from the last checkpoint and train on to a later step.
    args = ["fit", "--config", str(config), "--trainer.max_steps=9", "--ckpt_path", str(last)]
    assert qprl_main(args) == 0
    assert torch.load(last, map_location="cpu", weights_only=True)["global_step"] == 9


def test_print_config_lists_the_model_sections(
    config: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert qprl_main(["fit", "--config", str(config), "--print_config"]) == 0
    printed = yaml.safe_load(capsys.readouterr().out)
    assert printed["model"]["class_path"] == "qprl_offline.learners.qprl.QPRL"
    model = printed["model"]["init_args"]
    assert model["critic"]["trajectory"] in ("one_sided", "two_sided")
    assert model["actor"]["lyapunov_epsilon"] > 0
    assert "spec" not in model  # linked from the data module, never configured
    assert printed["data"]["dataset_id"] == "qprl/pointmaze-umaze-asym-v0"


def test_an_unknown_config_key_is_a_clear_error(
    config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cfg = yaml.safe_load(config.read_text())
    cfg["model"]["init_args"]["critic"]["epsilonn"] = 0.1
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(cfg))
    assert qprl_main(["fit", "--config", str(bad)]) == 2
    err = capsys.readouterr().err
    assert "'critic' does not accept option 'epsilonn'" in err
    assert "--print_config" in err
    assert not (tmp_path / "runs").exists()  # nothing was trained or written


def test_seed_everything_seeds_the_model_and_the_data(config: Path, tmp_path: Path) -> None:
    # The learner seeds its own init and the data module its batch stream: one flag sets both.
    assert qprl_main(["fit", "--config", str(config), "--seed_everything", "3"]) == 0
    last = tmp_path / "runs" / "qprl-pointmaze-umaze" / "checkpoints" / "last.ckpt"
    payload = torch.load(last, map_location="cpu", weights_only=True)
    assert payload["hyper_parameters"]["seed"] == 3
    assert payload["datamodule_hyper_parameters"]["seed"] == 3


def _fails_cleanly(args: list[str], capsys: pytest.CaptureFixture[str], match: str) -> str:
    """The command exits non-zero with one paragraph naming the problem, no traceback."""
    code = qprl_main(args)
    err = capsys.readouterr().err
    assert code != 0
    assert "Traceback" not in err and " ".join(err.split()).find(match) >= 0, err
    return err


def test_data_and_budget_mistakes_are_one_paragraph(
        config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    base = ["fit", "--config", str(config)]
    _fails_cleanly([*base, "--data.dataset_id", "qprl/nope-v0"], capsys,
                   "Dataset 'qprl/nope-v0' not found")
    _fails_cleanly([*base, "--trainer.max_steps", "0"], capsys, "trainer.max_steps is 0")
    _fails_cleanly([*base, "--trainer.max_steps", "-5"], capsys, "positive step budget")
    _fails_cleanly([*base, "--data.batch_size", "100000"], capsys, "exceeds the")
    _fails_cleanly([*base, "--model.init_args.optim.critic_lr", "-1"], capsys, "must be > 0")
    (tmp_path / "foreign.ckpt").write_text("not a checkpoint")
    for ckpt in ("foreign.ckpt", "missing.ckpt"):
        _fails_cleanly([*base, "--ckpt_path", str(tmp_path / ckpt)], capsys,
                       "use --ckpt_path last")
    assert not (tmp_path / "runs" / "qprl-pointmaze-umaze" / "checkpoints").exists()


def test_last_checkpoint_is_the_final_step_whatever_the_cadence(config: Path,
                                                                tmp_path: Path) -> None:
    # checkpoints every 3 steps, 7 steps: the cadence alone would leave last.ckpt at step 6
    assert qprl_main(["fit", "--config", str(config), "--trainer.max_steps", "7"]) == 0
    folder = tmp_path / "runs" / "qprl-pointmaze-umaze" / "checkpoints"
    payload = torch.load(folder / "last.ckpt", map_location="cpu", weights_only=True)
    assert payload["global_step"] == 7
    assert not list(folder.glob("*.tmp-*"))  # written through a temporary file, renamed


def test_resuming_on_other_data_is_refused(
        config: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert qprl_main(["fit", "--config", str(config)]) == 0
    last = tmp_path / "runs" / "qprl-pointmaze-umaze" / "checkpoints" / "last.ckpt"
    before = last.read_bytes()
    _fails_cleanly(["fit", "--config", str(config), "--trainer.max_steps", "9",
                    "--data.dataset_id", "qprl/pointmaze-umaze-sym-v0", "--ckpt_path", "last"],
                   capsys, "start a fresh run")
    assert last.read_bytes() == before  # the checkpoint was not re-tagged
    # the same data resumes
    assert qprl_main(["fit", "--config", str(config), "--trainer.max_steps", "9",
                      "--ckpt_path", "last"]) == 0
    assert torch.load(last, map_location="cpu", weights_only=True)["global_step"] == 9


def test_a_failed_checkpoint_write_leaves_the_previous_one(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import errno

    from qprl_offline.errors import QPRLError
    from qprl_offline.learners.checkpoints import AtomicCheckpointIO

    io = AtomicCheckpointIO()
    target = tmp_path / "last.ckpt"
    io.save_checkpoint({"global_step": 1}, target)
    good = target.read_bytes()

    def full_disk(obj: object, fh: object) -> None:
        fh.write(b"partial")  # type: ignore[attr-defined]
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(torch, "save", full_disk)
    with pytest.raises(QPRLError, match="the disk is full.*intact"):
        io.save_checkpoint({"global_step": 2}, target)
    assert target.read_bytes() == good
    assert not list(tmp_path.glob("last.ckpt.tmp-*"))
