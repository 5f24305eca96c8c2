"""The commands one benchmark run executes: ``qprl fit`` with the suite's budget laid over
the method's trainer config, then ``qprl eval`` of its last checkpoint."""

from __future__ import annotations

import math
import shlex
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from qprl_offline.bench.suite import PLANNER_SWITCHES as SWITCHES
from qprl_offline.bench.suite import RunSpec, Suite

TIMING_FILE = "timing.json"
"""TrainTimer's output in a run's folder."""


def _merge(base: dict[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _merge(dict(out[key]), value)
        else:
            out[key] = value
    return out


def _subclass_sections(config: Path) -> set[str]:
    """Top-level sections (model, data) the trainer config gives by class_path (LightningCLI
    subclass mode): overrides of those go under their init_args."""
    try:
        data = yaml.safe_load(config.read_text()) or {}
    except (OSError, yaml.YAMLError):
        return set()
    if not isinstance(data, Mapping):
        return set()
    return {k for k in ("model", "data")
            if isinstance(data.get(k), Mapping) and "class_path" in data[k]}


def checkpoint_interval(max_steps: int, every: int) -> int:
    """A checkpoint interval that divides max_steps, so the final step is always saved."""
    every = max(1, min(every, max_steps))
    return every if max_steps % every == 0 else math.gcd(max_steps, every)


def fit_overrides(suite: Suite, run: RunSpec, folder: Path, config: Path) -> dict[str, Any]:
    """The generated second ``--config``: the budget, the seed and the run's own folders."""
    folder = Path(folder).resolve()
    callbacks: list[dict[str, Any]] = [{
        "class_path": "qprl_offline.bench.timer.TrainTimer",
        "init_args": {"path": str(folder / TIMING_FILE)},
    }, {
        "class_path": "lightning.pytorch.callbacks.ModelCheckpoint",
        "init_args": {
            "dirpath": str(folder / "checkpoints"),
            "save_last": True,
            "every_n_train_steps": checkpoint_interval(run.budget.max_steps,
                                                       suite.training.checkpoint_every),
        },
    }]
    if suite.training.periodic_eval_every and run.method.policy:  # a critic cannot act
        init: dict[str, Any] = {
            "every_n_steps": min(suite.training.periodic_eval_every, run.budget.max_steps),
            "episodes": suite.training.periodic_eval_episodes,
            "random_goals": 0,
        }
        if run.dataset.protocol is not None:
            init["protocol"] = str(run.dataset.protocol)
        callbacks.append({"class_path": "qprl_offline.evaluation.callback.PeriodicEvalCallback",
                          "init_args": init})
    overrides: dict[str, Any] = {
        "seed_everything": run.seed,
        "trainer": {
            "max_steps": run.budget.max_steps,
            "default_root_dir": str(folder),
            "enable_progress_bar": False,
            "logger": [{
                "class_path": "lightning.pytorch.loggers.CSVLogger",
                "init_args": {"save_dir": str(folder), "name": "csv"},
            }],
            "callbacks": callbacks,
        },
    }
    sections = _subclass_sections(config)
    data = {**run.method.data, "dataset_id": run.dataset.dataset_id,
            "batch_size": run.batch_size}
    overrides["data"] = {"init_args": data} if "data" in sections else data
    # `qprl fit` links seed_everything to the learner's and the data module's own seeds.
    if run.method.model:
        model = dict(run.method.model)
        overrides["model"] = {"init_args": model} if "model" in sections else model
    return overrides


def fit_args(config: Path, overrides: Path, seed: int, ckpt: Path | None) -> list[str]:
    """``qprl fit`` arguments for one run (resuming from ``ckpt`` when given)."""
    args = ["fit", "--config", str(config), "--config", str(overrides),
            "--seed_everything", str(seed)]
    if ckpt is not None:
        args += ["--ckpt_path", str(ckpt)]
    return args


def eval_args(run: RunSpec, ckpt: Path, out: Path, metrics_csv: Path | None,
              controller: Path | None = None, shield_critic: Path | None = None) -> list[str]:
    """``qprl eval`` arguments for one run's checkpoint (``controller``: the checkpoint that
    follows its planner's or the oracle's waypoints; ``shield_critic``: the one whose Q_c
    filters its actions)."""
    args = ["eval", str(ckpt), "--out", str(out),
            "--episodes", str(run.evaluation.episodes_per_task),
            "--random-goals", str(run.evaluation.random_goals), "--quiet"]
    if run.dataset.protocol is not None:
        args += ["--protocol", str(run.dataset.protocol)]
    if not run.evaluation.reference:
        args.append("--no-reference")
    if not run.evaluation.figures:
        args.append("--no-figures")
    if metrics_csv is not None:
        args += ["--metrics-csv", str(metrics_csv)]
    if run.method.planner is not None:
        args.append("--planner")
        for key, value in run.method.planner.items():
            if key in SWITCHES:  # a switch, not an option with a value
                args += [f"--{key.replace('_', '-')}"] if value else []
                continue
            flag = "--planner-sampling" if key == "sampling" else f"--{key.replace('_', '-')}"
            args += [flag, str(value)]
    if run.method.oracle_route is not None:
        args += ["--oracle-route", str(run.method.oracle_route)]
    if run.method.temperature:
        args += ["--temperature", str(run.method.temperature)]
    if controller is not None:
        args += ["--controller", str(controller)]
    shield = run.method.shield
    if shield is not None:
        if shield_critic is not None:
            args += ["--shield-critic", str(shield_critic),
                     "--shield-delta", str(shield["delta"])]
        if "lookahead" in shield:
            args += ["--shield-lookahead", str(shield["lookahead"])]
        if "candidates" in shield:
            args += ["--shield-candidates", str(shield["candidates"])]
    return args


def shown(args: Sequence[str]) -> str:
    """The command a person would type for ``qprl ARGS``."""
    return "qprl " + " ".join(shlex.quote(a) for a in args)
