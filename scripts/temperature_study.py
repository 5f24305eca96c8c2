"""Greedy against sampled discrete actions: every finished run of a benchmark suite on a
discrete-action dataset, evaluated again on its protocol's tasks with ``qprl eval
--temperature T`` for each T (0 = greedy, what the suite's own tables use); success and
cost / C* per method, dataset and T, mean ± std over seeds, as a Markdown table.

    python scripts/temperature_study.py --suite eval/suites/paper-envs.yaml \\
        [--runs runs] [--temperatures 0 0.5 1] [--out eval/results/paper-envs/temperature.md]
"""

from __future__ import annotations

import argparse
import tempfile
from collections import defaultdict
from pathlib import Path

import numpy as np

from qprl_offline.bench.store import read_record, run_folder
from qprl_offline.bench.suite import load_suite
from qprl_offline.cli.evaluate import evaluate_checkpoint
from qprl_offline.evaluation.context import load_checkpoint


def _cell(values: list[float], scale: float, digits: int) -> str:
    vals = [v * scale for v in values if v is not None and np.isfinite(v)]
    if not vals:
        return "–"
    return f"{np.mean(vals):.{digits}f} ± {np.std(vals):.{digits}f}" + (
        f" ({len(vals)}/{len(values)})" if len(vals) < len(values) else "")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", required=True)
    ap.add_argument("--runs", default="runs")
    ap.add_argument("--temperatures", type=float, nargs="+", default=[0.0, 0.5, 1.0])
    ap.add_argument("--out", help="Markdown file to write (default: print only)")
    args = ap.parse_args()
    suite = load_suite(args.suite)
    results: dict[tuple[str, str, float], list[tuple[float, float]]] = defaultdict(list)
    seeds: dict[tuple[str, str], set[int]] = defaultdict(set)
    with tempfile.TemporaryDirectory() as tmp:
        for run in suite.runs():
            folder = run_folder(args.runs, run)
            record = read_record(folder)
            ckpt = folder / "checkpoints" / "last.ckpt"
            if (run.source is not None or record is None or not ckpt.is_file()
                    or record.get("fingerprint") != run.fingerprint):
                continue
            if not load_checkpoint(ckpt).model.action_space.discrete:
                continue
            key = (run.method.name, run.dataset.name)
            seeds[key].add(run.seed)
            for t in args.temperatures:
                result, _ = evaluate_checkpoint(
                    ckpt, Path(tmp) / f"{run.name}-{t}", protocol=run.dataset.protocol,
                    random_goals=0, reference=False, figures=False, temperature=t)
                overall = result.overall()
                results[(*key, t)].append(
                    (overall["success_rate"], overall["cost_efficiency"]))
                print(f"{run.name} T={t:g}: success {overall['success_rate']:.2f}, "
                      f"cost/C* {overall['cost_efficiency']}", flush=True)
    datasets = sorted({d for _, d in seeds}, key=list(suite.datasets).index)
    lines = [f"# Greedy vs sampled discrete actions ({suite.name})", "",
             f"Command: `python scripts/temperature_study.py --suite {args.suite} --temperatures "
             f"{' '.join(f'{t:g}' for t in args.temperatures)}`. Each finished run's last "
             "checkpoint on its protocol's tasks (no random goals); T = 0 is greedy (the "
             "suite's own tables), T > 0 samples p^(1/T) from a generator seeded by the "
             "protocol. Mean ± std over seeds.", ""]
    for metric, title, scale, digits in (("success", "Success (%)", 100.0, 1),
                                         ("cost", "Cost / C* over successful episodes", 1.0, 2)):
        for d in datasets:
            lines += [f"## {title}: {suite.datasets[d].label}", "",
                      "| Method | seeds | " + " | ".join(f"T = {t:g}" for t in args.temperatures)
                      + " |", "|---|---|" + "---|" * len(args.temperatures)]
            for m in suite.methods:
                if (m, d) not in seeds:
                    continue
                cells = [_cell([r[0 if metric == "success" else 1]
                                for r in results[(m, d, t)]], scale, digits)
                         for t in args.temperatures]
                lines.append(f"| {suite.methods[m].label} | {len(seeds[(m, d)])} | "
                             + " | ".join(cells) + " |")
            lines.append("")
    text = "\n".join(lines)
    print(text)
    if args.out:
        Path(args.out).parent.mkdir(parents=True, exist_ok=True)
        Path(args.out).write_text(text + "\n")


if __name__ == "__main__":
    main()
