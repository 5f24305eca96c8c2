"""``qprl demo``: the whole job on PointMaze-UMaze, from nothing to a report.

Build the dataset with the scripted noisy expert, relabel it with the asymmetric
terrain cost, train QPRL with the shipped config, evaluate the checkpoint online in
MuJoCo with the same cost model, and write the table and figures to one folder.
Each stage is the library's own public entry point, so the demo is also a check that
they fit together.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from qprl_offline.errors import QPRLError

REPO_ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class DemoPlan:
    """The sizes of one demo run; ``--quick`` swaps in a smoke-test plan."""

    dataset_steps: int
    """Environment steps the expert collects (the full recipe is D4RL-sized: 1M)."""
    train_steps: int | None
    """Gradient steps for QPRL; None keeps the trainer config's own budget."""
    episodes_per_task: int
    """Online evaluation episodes per protocol task."""
    random_goals: int
    """Extra evaluation episodes with random start/goal cells."""
    id_suffix: str
    """Appended to the dataset names so demo data never clobbers full-size datasets."""


FULL = DemoPlan(dataset_steps=300_000, train_steps=None, episodes_per_task=10,
                random_goals=20, id_suffix="demo")
QUICK = DemoPlan(dataset_steps=4_000, train_steps=60, episodes_per_task=1,
                 random_goals=0, id_suffix="quick")

RECIPE = REPO_ROOT / "datasets" / "pointmaze-umaze.yaml"
TRAINER = REPO_ROOT / "trainers" / "qprl-pointmaze-umaze.yaml"
PROTOCOL = REPO_ROOT / "eval" / "pointmaze-umaze.yaml"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="qprl demo", description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true",
                   help="tiny dataset, a few training steps, one episode per task (smoke test)")
    p.add_argument("--out", type=Path, default=None,
                   help="report folder (default: reports/demo-<time>, or reports/quick-<time>)")
    p.add_argument("--results-dir", type=Path, default=None,
                   help="also copy the report here (the README's figures come from "
                        "eval/results/demo-pointmaze-umaze)")
    p.add_argument("--rebuild", action="store_true",
                   help="rebuild the demo datasets even if they exist")
    p.add_argument("--dataset-steps", type=int, default=None)
    p.add_argument("--train-steps", type=int, default=None)
    p.add_argument("--episodes", type=int, default=None, help="evaluation episodes per task")
    p.add_argument("--seed", type=int, default=0, help="training seed")
    return p


def _plan(args: argparse.Namespace) -> DemoPlan:
    plan = QUICK if args.quick else FULL
    overrides = {
        "dataset_steps": args.dataset_steps,
        "train_steps": args.train_steps,
        "episodes_per_task": args.episodes,
    }
    for key, value in overrides.items():
        if value is not None and value < 1:
            raise QPRLError(f"--{key.replace('_', '-')} must be at least 1, got {value}.")
    return dataclasses.replace(plan, **{k: v for k, v in overrides.items() if v is not None})


def _demo_recipe(plan: DemoPlan) -> Any:
    """The shipped UMaze recipe with demo-specific dataset ids."""
    from qprl_offline.data.recipes import load_recipe

    recipe = load_recipe(RECIPE)

    def renamed(dataset_id: str) -> str:
        stem, version = dataset_id.rsplit("-v", 1)
        return f"{stem}-{plan.id_suffix}-v{version}"

    relabel = tuple(dataclasses.replace(e, dataset_id=renamed(e.dataset_id))
                    for e in recipe.relabel)
    return dataclasses.replace(recipe, dataset_id=renamed(recipe.dataset_id), relabel=relabel,
                               total_steps=plan.dataset_steps)


def _stage(title: str) -> float:
    print(f"\n=== {title} ===", flush=True)
    return time.perf_counter()


def _datasets(plan: DemoPlan, rebuild: bool) -> str:
    """Build and relabel the demo data unless it is already there; return the asym id."""
    from qprl_offline.data.collect import build_dataset
    from qprl_offline.paths import dataset_dir

    recipe = _demo_recipe(plan)
    asym = next(e.dataset_id for e in recipe.relabel if "-asym-" in e.dataset_id)
    ids = [recipe.dataset_id, *(e.dataset_id for e in recipe.relabel)]
    if not rebuild and all(dataset_dir(i).exists() for i in ids):
        print(f"reusing {', '.join(ids)} (pass --rebuild to collect them again)")
        return asym
    info = build_dataset(recipe, force=True)
    print(f"built {info['dataset_id']}: {info['episodes']} episodes, {info['steps']} steps, "
          f"{info['steps_per_second']:.0f} steps/s; relabelled {', '.join(info['relabelled'])}")
    return asym


def _train(plan: DemoPlan, dataset_id: str, run_dir: Path, seed: int) -> Path:
    """Train with the shipped trainer config; the demo only redirects its outputs."""
    from qprl_offline.cli.fit import main as fit_main

    overrides = {
        "seed_everything": seed,
        "trainer": {
            "default_root_dir": str(run_dir),
            "logger": [
                {"class_path": "lightning.pytorch.loggers.CSVLogger",
                 "init_args": {"save_dir": str(run_dir), "name": "csv"}},
                {"class_path": "lightning.pytorch.loggers.TensorBoardLogger",
                 "init_args": {"save_dir": str(run_dir), "name": "tb"}},
            ],
            "callbacks": [
                {"class_path": "lightning.pytorch.callbacks.ModelCheckpoint",
                 "init_args": {"dirpath": str(run_dir / "checkpoints"), "save_last": True,
                               "every_n_train_steps": min(1000, plan.train_steps or 1000)}},
            ],
        },
        "data": {"dataset_id": dataset_id},
    }
    if plan.train_steps is not None:
        overrides["trainer"]["max_steps"] = plan.train_steps
    run_dir.mkdir(parents=True, exist_ok=True)
    demo_config = run_dir / "demo-overrides.yaml"
    demo_config.write_text(yaml.safe_dump(overrides, sort_keys=False))
    code = fit_main(["--config", str(TRAINER), "--config", str(demo_config)])
    if code != 0:
        raise QPRLError(f"Training failed (exit status {code}); its log is above.")
    checkpoint = run_dir / "checkpoints" / "last.ckpt"
    if not checkpoint.is_file():
        raise QPRLError(f"Training finished but wrote no {checkpoint}.")
    return checkpoint


def _metrics_csv(run_dir: Path) -> Path | None:
    found = sorted(run_dir.glob("csv/version_*/metrics.csv"))
    return found[-1] if found else None


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    plan = _plan(args)
    stamp = time.strftime("%Y%m%d-%H%M%S")
    out = args.out or Path("reports") / f"{'quick' if args.quick else 'demo'}-{stamp}"
    out = out.resolve()
    timings: dict[str, float] = {}
    start = time.perf_counter()

    t = _stage(f"1/3 dataset: {plan.dataset_steps} expert steps on PointMaze-UMaze, relabelled")
    dataset_id = _datasets(plan, args.rebuild)
    timings["dataset_s"] = time.perf_counter() - t

    budget = f"{plan.train_steps} steps" if plan.train_steps else f"the budget of {TRAINER.name}"
    t = _stage(f"2/3 training QPRL on {dataset_id} for {budget}")
    checkpoint = _train(plan, dataset_id, out / "run", args.seed)
    timings["train_s"] = time.perf_counter() - t

    t = _stage(f"3/3 online evaluation in MuJoCo ({plan.episodes_per_task} episodes per task)")
    from qprl_offline.cli.evaluate import evaluate_checkpoint

    _, paths = evaluate_checkpoint(
        checkpoint, out / "eval", protocol=PROTOCOL, episodes=plan.episodes_per_task,
        random_goals=plan.random_goals, metrics_csv=_metrics_csv(out / "run"),
        show_progress=True,
    )
    timings["eval_s"] = time.perf_counter() - t
    timings["total_s"] = time.perf_counter() - start

    manifest = {
        "plan": dataclasses.asdict(plan),
        "seed": args.seed,
        "dataset_id": dataset_id,
        "checkpoint": str(checkpoint),
        "timings": {k: round(v, 1) for k, v in timings.items()},
        "command": "qprl demo" + (" --quick" if args.quick else ""),
    }
    (out / "demo.json").write_text(json.dumps(manifest, indent=2) + "\n")
    summary = paths["summary"].read_text()
    print("\n" + summary)
    print(f"Timings: dataset {timings['dataset_s']:.0f} s, training {timings['train_s']:.0f} s, "
          f"evaluation {timings['eval_s']:.0f} s, total {timings['total_s'] / 60:.1f} min")
    if args.results_dir is not None:
        _publish(out, args.results_dir.resolve(), paths)
    print(f"\nReport: {out / 'eval'} (summary.md, results.json, figures); run logs: {out / 'run'}")
    return 0


def _publish(out: Path, target: Path, paths: dict[str, Path]) -> None:
    """Copy the report (not the checkpoint or logs) to a committed results folder."""
    import shutil

    target.mkdir(parents=True, exist_ok=True)
    for path in paths.values():
        if path.is_file():
            shutil.copy2(path, target / path.name)
    shutil.copy2(out / "demo.json", target / "demo.json")
    print(f"Copied the report to {target}")


if __name__ == "__main__":
    sys.exit(main())
