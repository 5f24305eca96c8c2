"""How much does success swing late in training? For every finished run of a benchmark suite,
the range (max - min, in points) of the periodic evaluations' success (``eval/success``) over
the last quarter of training, per method and dataset (mean and max over seeds), beside the
range that sampling alone gives when each evaluation's episodes are an independent draw at
the run's late mean success rate (binomial, seeded): how finely evaluations this small
measure a success rate. The periodic evaluations replay the same seeded episodes, so their
outcomes are correlated, and a policy that did not change at all would score alike each time.

    python scripts/success_swings.py --suite eval/suites/headline.yaml [--runs runs]
"""

from __future__ import annotations

import argparse
from collections import defaultdict

import numpy as np

from qprl_offline.bench.store import metrics_files, read_record, run_folder
from qprl_offline.bench.suite import load_suite
from qprl_offline.evaluation.figures import read_metrics_csv
from qprl_offline.families.protocols import load_protocol

KEY = "eval/success"


def sampling_range(success: float, episodes: int, evaluations: int, draws: int = 20000,
                   seed: int = 0) -> float:
    """Expected max - min (points) of ``evaluations`` success rates over ``episodes`` episodes
    each, when every episode succeeds with probability ``success``."""
    rng = np.random.default_rng(seed)
    rates = rng.binomial(episodes, success, size=(draws, evaluations)) / episodes
    return 100.0 * float((rates.max(axis=1) - rates.min(axis=1)).mean())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--suite", required=True)
    ap.add_argument("--runs", default="runs")
    ap.add_argument("--fraction", type=float, default=0.25, help="last part of training")
    args = ap.parse_args()
    suite = load_suite(args.suite)
    swings: dict[tuple[str, str], list[float]] = defaultdict(list)
    floors: dict[tuple[str, str], list[float]] = defaultdict(list)
    for run in suite.runs():
        if run.source is not None:
            continue  # evaluation-only rows have no training curve of their own
        folder = run_folder(args.runs, run)
        record = read_record(folder)
        if record is None or record.get("fingerprint") != run.fingerprint:
            continue
        steps, values = [], []
        for csv in metrics_files(folder):
            series = read_metrics_csv(csv).get(KEY)
            if series is not None:
                steps += list(series[0])
                values += list(series[1])
        if not steps:
            continue
        steps_a, values_a = np.asarray(steps), np.asarray(values)
        late = steps_a >= (1.0 - args.fraction) * run.budget.max_steps
        if late.sum() >= 2:
            key = (run.method.label, run.dataset.label)
            swings[key].append(100.0 * float(values_a[late].max() - values_a[late].min()))
            if run.dataset.protocol is not None:
                tasks = len(load_protocol(run.dataset.protocol).tasks)
                episodes = suite.training.periodic_eval_episodes * tasks
                floors[key].append(sampling_range(float(values_a[late].mean()), episodes,
                                                  int(late.sum())))
    print(f"| Method | Dataset | Seeds | Swing over the last {args.fraction:.0%} (points): "
          "mean | max | Sampling alone: mean |")
    print("|---|---|---|---|---|---|")
    for (method, dataset), values in sorted(swings.items()):
        floor = f"{np.mean(floors[(method, dataset)]):.0f}" if floors[(method, dataset)] else "–"
        print(f"| {method} | {dataset} | {len(values)} | {np.mean(values):.0f} | "
              f"{np.max(values):.0f} | {floor} |")


if __name__ == "__main__":
    main()
