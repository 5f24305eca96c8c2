"""``qprl dataset``: build, inspect, import, export and relabel Minari datasets.

Each subcommand is a thin layer over a library function in ``qprl_offline.data``;
user mistakes raise QPRLError, which ``qprl_offline.cli`` prints without a traceback.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping
from typing import Any

from qprl_offline.errors import QPRLError


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="qprl dataset", description="Build, inspect, import, export and relabel datasets."
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    p = sub.add_parser("build", help="collect a dataset from a recipe (and relabel it)")
    p.add_argument("recipe", metavar="RECIPE.yaml",
                   help="recipe file, e.g. datasets/pointmaze-umaze.yaml")
    p.add_argument("--steps", type=int, help="override the recipe's total_steps")
    p.add_argument("--workers", type=int, help="override the recipe's num_workers")
    p.add_argument("--force", action="store_true", help="replace existing output datasets")
    p.add_argument("--no-progress", action="store_true", help="hide the progress bar")

    p = sub.add_parser("info", help="print episodes, steps, spaces, cost model and provenance")
    p.add_argument("dataset_id", metavar="ID")

    p = sub.add_parser("import-d4rl", help="import a D4RL maze2d HDF5 file")
    p.add_argument("file", metavar="FILE")
    p.add_argument("--out", required=True, metavar="ID", help="output dataset id")
    p.add_argument("--env-id", help="env the file was recorded in, e.g. PointMaze_UMaze-v3")
    p.add_argument("--maze-map", help="standard map name (umaze, medium, large) or a JSON list")
    p.add_argument("--force", action="store_true", help="replace an existing output dataset")

    p = sub.add_parser("export-d4rl", help="write a dataset in the D4RL maze2d layout")
    p.add_argument("dataset_id", metavar="ID")
    p.add_argument("--out", required=True, metavar="FILE", help="output .hdf5 file")

    p = sub.add_parser("relabel", help="write a cost-relabelled copy of a dataset")
    p.add_argument("src", metavar="SRC", help="source dataset id")
    p.add_argument("--cost", required=True, metavar="COST.yaml", help="cost config file")
    p.add_argument("--out", required=True, metavar="DST", help="output dataset id")
    p.add_argument("--force", action="store_true", help="replace an existing output dataset")

    sub.add_parser("list", help="list local datasets")
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one ``qprl dataset`` subcommand; returns the exit status."""
    try:
        args = _parser().parse_args(argv)
    except SystemExit as exit_:  # argparse already printed the usage message
        return int(exit_.code or 0)
    handler = {
        "build": _build,
        "info": _info,
        "import-d4rl": _import,
        "export-d4rl": _export,
        "relabel": _relabel,
        "list": _list,
    }[args.command]
    return handler(args)


def _build(args: argparse.Namespace) -> int:
    from qprl_offline.data.collect import build_dataset

    for name in ("steps", "workers"):
        value = getattr(args, name)
        if value is not None and value < 1:
            raise QPRLError(f"--{name} must be at least 1, got {value}.")
    result = build_dataset(
        args.recipe, steps=args.steps, workers=args.workers, force=args.force,
        progress=not args.no_progress,
    )
    if result.get("resumed"):
        print(f"kept {result['dataset_id']} ({result['episodes']} episodes, {result['steps']} "
              f"steps): the interrupted build's relabel stage was finished")
    else:
        print(
            f"built {result['dataset_id']}: {result['episodes']} episodes, {result['steps']} "
            f"steps, {result['goals_reached']} goals reached; collected at "
            f"{result['steps_per_second']:.0f} steps/s"
        )
    for dataset_id in result["relabelled"]:
        print(f"relabelled -> {dataset_id}")
    return 0


def _import(args: argparse.Namespace) -> int:
    from qprl_offline.data.d4rl import import_d4rl

    maze_map: Any = args.maze_map
    if maze_map is not None and maze_map.lstrip().startswith("["):
        try:
            maze_map = json.loads(maze_map)
        except json.JSONDecodeError as err:
            raise QPRLError(f"--maze-map is not valid JSON ({err}): {args.maze_map!r}") from None
    path = import_d4rl(args.file, args.out, env_id=args.env_id, maze_map=maze_map,
                       force=args.force)
    print(f"imported {args.file} -> {args.out} ({path})")
    return 0


def _export(args: argparse.Namespace) -> int:
    from qprl_offline.data.d4rl import export_d4rl

    path = export_d4rl(args.dataset_id, args.out)
    print(f"exported {args.dataset_id} -> {path}")
    return 0


def _relabel(args: argparse.Namespace) -> int:
    from qprl_offline.data.relabel import relabel_dataset

    path = relabel_dataset(args.src, args.cost, args.out, force=args.force, progress=True)
    print(f"relabelled {args.src} with {args.cost} -> {args.out} ({path})")
    return 0


def _list(args: argparse.Namespace) -> int:
    from qprl_offline.data.storage import list_datasets
    from qprl_offline.paths import datasets_root

    datasets = list_datasets()
    if not datasets:
        print(f"no datasets under {datasets_root()}")
        return 0
    for dataset_id, meta in datasets.items():
        kind = (meta.get("qprl") or {}).get("kind", "foreign") if isinstance(meta, Mapping) else ""
        print(f"{dataset_id:<45} {meta.get('total_episodes', '?'):>7} episodes "
              f"{meta.get('total_steps', '?'):>9} steps  {kind}")
    return 0


def _info(args: argparse.Namespace) -> int:
    print(describe_dataset(args.dataset_id))
    return 0


def describe_dataset(dataset_id: str) -> str:
    """A human summary: size, spaces, envs, cost model, provenance and a few statistics."""
    from qprl_offline.data.storage import (
        iter_episodes,
        load_dataset,
        read_qprl_metadata,
        summarize_episodes,
    )

    dataset = load_dataset(dataset_id)
    raw = dataset.storage.metadata
    qprl = read_qprl_metadata(dataset)
    lines = [
        f"dataset      {dataset_id}",
        f"path         {dataset.storage.data_path}",
        f"episodes     {dataset.total_episodes}",
        f"steps        {dataset.total_steps}",
        f"size         {raw.get('dataset_size', '?')} MB",
        f"observations {dataset.observation_space}",
        f"actions      {dataset.action_space}",
    ]
    spec = dataset.spec.env_spec
    if spec is not None:
        lines.append(f"env          {spec.id} (max_episode_steps={spec.max_episode_steps}, "
                     f"{_kwargs_summary(spec.kwargs)})")
    eval_spec = raw.get("eval_env_spec")
    if isinstance(eval_spec, str):
        ev = json.loads(eval_spec)
        lines.append(f"eval env     {ev.get('id')} (max_episode_steps="
                     f"{ev.get('max_episode_steps')}, {_kwargs_summary(ev.get('kwargs') or {})})")
    lines.append(f"kind         {qprl.get('kind', 'foreign (not written by qprl-offline)')}")
    if qprl.get("source_dataset"):
        lines.append(f"source       {qprl['source_dataset']}")
    cost = qprl.get("cost_model")
    if isinstance(cost, Mapping):
        lines.append(f"cost model   {_cost_summary(cost)}")
    recipe = qprl.get("recipe")
    if isinstance(recipe, Mapping):
        lines.append(f"recipe       {recipe.get('source')} (seed {recipe.get('seed')}, "
                     f"{recipe.get('total_steps')} steps, {recipe.get('num_workers')} workers)")
    if qprl.get("origin"):
        lines.append(f"origin       {qprl['origin']} {qprl.get('source_file', '')}".rstrip())
    versions = qprl.get("versions")
    if isinstance(versions, Mapping):
        lines.append("versions     " + ", ".join(f"{k} {v}" for k, v in versions.items()))
    if raw.get("requirements"):
        lines.append("requirements " + ", ".join(raw["requirements"]))
    summary = qprl.get("summary")
    if not isinstance(summary, Mapping) or summary.get("steps") != dataset.total_steps:
        summary = summarize_episodes(iter_episodes(dataset))  # foreign data: read it once
    lines.extend(_statistics(summary))
    if raw.get("description"):
        lines.append(f"description  {raw['description']}")
    return "\n".join(lines)


def _kwargs_summary(kwargs: Mapping[str, Any]) -> str:
    parts = []
    for k, v in kwargs.items():
        if k in ("maze_map", "grid_map") and isinstance(v, list):
            v = f"<{len(v)}x{len(v[0]) if v else 0} map>"
        parts.append(f"{k}={v}")
    return ", ".join(parts)


def _cost_summary(cost: Mapping[str, Any]) -> str:
    """One line for any family's cost config: its name, direction, scalar parameters and how
    many hazard regions it lists."""
    kind = "symmetric" if cost.get("symmetric") else "asymmetric"
    scalars = [f"{k} {v:g}" for k, v in cost.items()
               if isinstance(v, (int, float)) and not isinstance(v, bool)]
    terrain = cost.get("terrain")
    if isinstance(terrain, Mapping) and terrain.get("kind"):
        scalars.insert(0, f"terrain {terrain['kind']}")
    hazards = sum(len(v) for k, v in cost.items()
                  if k.startswith("hazard_") and isinstance(v, list))
    return (f"{cost.get('name') or cost.get('type')} ({kind}, type {cost.get('type')}, "
            f"{', '.join(scalars)}, {hazards} hazard regions)")


def _statistics(summary: Mapping[str, Any]) -> list[str]:
    if not summary.get("episodes"):
        return []
    length = summary["episode_length"]
    ends = (
        f"{summary['successful']} of {summary['episodes']} end successful (info is_success)"
        if "successful" in summary
        else f"{summary['terminated']} of {summary['episodes']} end at their goal (terminated)"
    )
    out = [
        f"episode len  mean {length['mean']:.1f}, min {length['min']}, max {length['max']}; "
        + ends,
        f"return       mean {summary['mean_return']:.3f} per episode",
    ]
    if "mean_step_cost" in summary:
        out.append(f"cost         mean {summary['mean_step_cost']:.4f} per step; "
                   f"{summary['hazard_entries']} hazard entries")
    return out
