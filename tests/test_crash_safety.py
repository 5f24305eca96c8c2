"""Dataset writes survive crashes: ``kill -9`` of a build while it writes, or during its
relabel stage, and a ``--force`` replace cut between its two renames. Each fault is real (a
subprocess killed with SIGKILL, or the first rename done and the second never)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import pytest
import yaml

from qprl_offline.data.collect import build_dataset
from qprl_offline.data.recipes import REPO_ROOT
from qprl_offline.data.storage import load_dataset, read_qprl_metadata, recover_interrupted_writes

pytestmark = pytest.mark.integration  # subprocesses, MuJoCo collection

RAW, ASYM, SYM = ("qprl/crash-v0", "qprl/crash-asym-v0", "qprl/crash-sym-v0")


def recipe(tmp_path: Path, steps: int) -> Path:
    path = tmp_path / "crash.yaml"
    path.write_text(yaml.safe_dump({
        "dataset_id": RAW, "maze_map": "umaze", "total_steps": steps, "seed": 0,
        "num_workers": 1, "max_episode_steps": 1000,
        "relabel": [{"cost": str(REPO_ROOT / "datasets/costs/umaze-asym.yaml"),
                     "dataset_id": ASYM},
                    {"cost": str(REPO_ROOT / "datasets/costs/umaze-sym.yaml"),
                     "dataset_id": SYM}],
    }))
    return path


def qprl_env(root: Path) -> dict[str, str]:
    return {**os.environ, "MINARI_DATASETS_PATH": str(root), "OMP_NUM_THREADS": "1"}


def run_then_kill(args: list[str], env: dict[str, str], when: Callable[[], bool],
                  cwd: Path | None = None, timeout: float = 240.0) -> None:
    """Start `qprl ARGS` in a subprocess and SIGKILL it once ``when()`` holds."""
    proc = subprocess.Popen([sys.executable, "-m", "qprl_offline.cli", *args], cwd=cwd, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    start = time.monotonic()
    try:
        while not when():
            if proc.poll() is not None:
                pytest.fail("the command finished before the fault could be injected")
            if time.monotonic() - start > timeout:
                pytest.fail("the fault point never came")
            time.sleep(0.01)
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()


def build_then_kill(recipe_path: Path, root: Path, when: Callable[[], bool]) -> None:
    run_then_kill(["dataset", "build", str(recipe_path), "--no-progress"], qprl_env(root), when)


def temp_folders(root: Path) -> list[Path]:
    return [p for p in root.iterdir() if p.name.startswith(".qprl-")] if root.exists() else []


def test_a_build_killed_while_writing_leaves_nothing_half_written(
        tmp_path: Path, minari_root: Path) -> None:
    path = recipe(tmp_path, 20_000)
    build_then_kill(path, minari_root, lambda: bool(temp_folders(minari_root)))
    assert temp_folders(minari_root) and not (minari_root / RAW).exists()
    # The next build cleans up after the dead one, then builds everything.
    result = build_dataset(path, steps=3000, progress=False)
    assert not temp_folders(minari_root)
    assert result["relabelled"] == [ASYM, SYM]
    assert load_dataset(ASYM).total_steps == load_dataset(RAW).total_steps


def test_a_build_killed_during_relabel_resumes_without_collecting(
        tmp_path: Path, minari_root: Path) -> None:
    path = recipe(tmp_path, 3000)
    build_then_kill(path, minari_root, lambda: (minari_root / RAW).exists()
                    and not (minari_root / SYM).exists())
    raw_before = (minari_root / RAW / "data" / "main_data.hdf5").read_bytes()
    assert not (minari_root / SYM).exists()
    result = build_dataset(path, progress=False)
    assert result["resumed"] and SYM in result["resumed"]
    assert (minari_root / RAW / "data" / "main_data.hdf5").read_bytes() == raw_before
    assert not temp_folders(minari_root)
    assert read_qprl_metadata(SYM)["kind"] == "relabelled"
    # a finished build refuses again, as before (nothing to resume)
    from qprl_offline.errors import QPRLError

    with pytest.raises(QPRLError, match="already exists"):
        build_dataset(path, progress=False)


def test_a_force_replace_cut_between_its_renames_is_put_back(
        tmp_path: Path, minari_root: Path) -> None:
    path = recipe(tmp_path, 3000)
    build_dataset(path, progress=False)
    final = minari_root / ASYM
    before = (final / "data" / "main_data.hdf5").read_bytes()
    # A temporary folder of a writer on another machine sharing the folder is left alone.
    import socket

    elsewhere = minari_root / ".qprl-tmp-1@another_host-abc"
    elsewhere.mkdir()
    # What _move_into_place does first, by a process here that then died (pid 2**22 + 1 is
    # free):
    host = socket.gethostname().replace("-", "_")
    holder = minari_root / f".qprl-old-{2**22 + 1}@{host}-x"
    holder.mkdir()
    (holder / "target").write_text(str(final))
    os.rename(final, holder / "old")
    assert not final.exists()
    # Reading the dataset puts the old copy back (as would the next write).
    assert load_dataset(ASYM).total_steps > 0
    assert (final / "data" / "main_data.hdf5").read_bytes() == before
    assert not holder.exists()
    assert recover_interrupted_writes() == []
    assert elsewhere.exists()


def _children(pid: int) -> list[int]:
    """Processes whose parent is ``pid``, from /proc (no procps needed)."""
    found = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[1]) == pid:
            found.append(int(stat.parent.name))
    return found


def _cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_text(errors="ignore")
    except OSError:  # exited meanwhile
        return ""


def _running(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="PR_SET_PDEATHSIG is Linux's")
def test_collection_workers_die_with_their_build(tmp_path: Path, minari_root: Path) -> None:
    path = recipe(tmp_path, 200_000)
    data = yaml.safe_load(path.read_text())
    data["num_workers"] = 2
    path.write_text(yaml.safe_dump(data))
    proc = subprocess.Popen(
        [sys.executable, "-m", "qprl_offline.cli", "dataset", "build", str(path), "--no-progress"],
        env=qprl_env(minari_root), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        start = time.monotonic()
        workers: list[int] = []
        while len(workers) < 2 and time.monotonic() - start < 120:
            # the pool's workers (the spawn start also runs a resource tracker)
            workers = [c for c in _children(proc.pid) if "spawn_main" in _cmdline(c)]
            time.sleep(0.1)
        assert len(workers) >= 2, "the build started no workers"
        time.sleep(1.0)  # let them register for the parent's death
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
        deadline = time.monotonic() + 20
        while any(_running(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_running(w) for w in workers)
    finally:
        if proc.poll() is None:
            proc.kill()


TINY = {"latent_dim": 16, "encoder_hidden": [32], "transition_hidden": [32],
        "potential_hidden": [32], "head_dim": 16, "head_components": 4, "head_hidden": [32],
        "actor_hidden": [32]}


def test_a_fit_killed_and_resumed_ends_with_the_same_weights(tmp_path: Path,
                                                             minari_root: Path) -> None:
    import torch

    sys.path.insert(0, str(Path(__file__).parent))
    from helpers_data import build_tiny_pointmaze

    build_tiny_pointmaze(steps=2000, seed=0)
    cfg = yaml.safe_load((REPO_ROOT / "trainers" / "qprl-pointmaze-umaze.yaml").read_text())
    cfg["model"]["init_args"]["network"] = TINY
    cfg["data"]["batch_size"] = 32
    cfg["trainer"].update(max_steps=400, enable_progress_bar=False, log_every_n_steps=50)
    cfg["trainer"]["logger"] = False
    for cb in cfg["trainer"]["callbacks"]:
        cb["init_args"]["every_n_train_steps"] = 100
    config = tmp_path / "tiny.yaml"
    config.write_text(yaml.safe_dump(cfg))
    env = qprl_env(minari_root)
    args = ["fit", "--config", str(config)]
    cmd = [sys.executable, "-m", "qprl_offline.cli", *args]
    whole, cut = tmp_path / "whole", tmp_path / "cut"
    whole.mkdir()
    cut.mkdir()
    subprocess.run(cmd, cwd=whole, env=env, check=True, capture_output=True, timeout=600)
    folder = cut / "runs" / "qprl-pointmaze-umaze" / "checkpoints"
    # last.ckpt is written atomically, so it is whole once it is there
    run_then_kill(args, env, lambda: (folder / "last.ckpt").is_file(), cwd=cut, timeout=300)
    killed_at = torch.load(folder / "last.ckpt", weights_only=True)["global_step"]
    assert 100 <= killed_at < 400
    subprocess.run([*cmd, "--ckpt_path", "last"], cwd=cut, env=env, check=True,
                   capture_output=True, timeout=600)
    a = torch.load(whole / "runs" / "qprl-pointmaze-umaze" / "checkpoints" / "last.ckpt",
                   weights_only=True)
    b = torch.load(folder / "last.ckpt", weights_only=True)
    assert a["global_step"] == b["global_step"] == 400
    assert a["state_dict"].keys() == b["state_dict"].keys()
    for key, value in a["state_dict"].items():
        assert torch.equal(value, b["state_dict"][key]), key
