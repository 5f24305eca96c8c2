"""Do the Lyapunov layer and the run-time shield cut hazard entries? A closer look at Table 3.

    MINARI_DATASETS_PATH=data/minari .venv/bin/python scripts/hazard_study.py \
        [--runs runs/pointmaze] [--out eval/results/pointmaze-hazards] [--episodes 50]

The benchmark evaluates each run on 10 episodes per task, so a hazard rate of 0.2 per episode
rests on about ten entries. This re-evaluates the finished QPRL and QPRL-without-Lyapunov runs
of the PointMaze suite on Medium (every seed found) with more episodes per task, each with and
without the run-time shield, and also the scripted expert (its noise-free planner, which knows
nothing of hazards) as a reference. It writes ``table.md`` (mean ± std over seeds, and the
entries pooled over all episodes) and ``results.json`` into ``--out``; each evaluation's own
report goes under ``<runs>/hazard-study/``. Needs the bench's runs: `qprl bench --suite
eval/suites/pointmaze.yaml --only 'qprl-medium-asym*,qprl-no-lyapunov*'`.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import minari
import numpy as np

from qprl_offline.cli.evaluate import evaluate_checkpoint
from qprl_offline.evaluation.report import load_results
from qprl_offline.families.registry import load_cost_model
from qprl_offline.learners.qprl import QPRL
from qprl_offline.version import __version__

VARIANTS = {"qprl-medium-asym": "QPRL", "qprl-no-lyapunov-medium-asym": "QPRL w/o Lyapunov layer"}
PROTOCOL = "eval/pointmaze-medium.yaml"
COST = "datasets/costs/medium-asym.yaml"
DATASET = "qprl/pointmaze-medium-asym-v0"
PHI_EPISODES = 300
METRICS = ("success_rate", "cost_efficiency", "hazard_entries", "lyapunov_break_rate")


def _seeds(runs: Path, prefix: str) -> list[tuple[int, Path]]:
    """(seed, last.ckpt) of every finished run of one variant, by seed."""
    found = []
    for run in sorted(runs.glob(f"{prefix}-s*")):
        ckpt = run / "checkpoints" / "last.ckpt"
        tail = run.name.removeprefix(f"{prefix}-s")
        if tail.isdigit() and (run / "results.json").is_file() and ckpt.is_file():
            found.append((int(tail), ckpt))
    return found


def _evaluate(source: str | Path, out: Path, *, episodes: int, shield: bool) -> dict[str, Any]:
    """Headline hazard numbers of one evaluation, reusing ``out``'s if it is of this very run
    (same checkpoint, newer than it, same episode count and shield), so a rerun adds seeds
    without repeating finished evaluations."""
    data = _finished(out, source, episodes=episodes, shield=shield)
    if data is None:
        evaluate_checkpoint(
            source, out, protocol=PROTOCOL, episodes=episodes, random_goals=0, shield=shield,
            cost=COST if str(source) == "expert" else None, reference=False, figures=False,
        )
        data = load_results(out)
    eps = [e for e in data["episodes"] if e["mode"] == "task"]
    return {
        **{k: math.nan if v is None else v for k, v in data["overall"].items() if k in METRICS},
        "episodes": len(eps),
        "hazard_total": int(sum(e["hazard_entries"] for e in eps)),
        "episodes_with_hazard": int(sum(e["hazard_entries"] > 0 for e in eps)),
    }


def _finished(
    out: Path, source: str | Path, *, episodes: int, shield: bool
) -> dict[str, Any] | None:
    path = out / "results.json"
    if not path.is_file():
        return None
    data = load_results(path)
    ckpt = Path(source)
    same_run = (
        data["protocol"]["episodes_per_task"] == episodes
        and bool(data["shield"]) == shield
        and (str(source) == "expert" or (
            data["checkpoint"] == str(ckpt) and path.stat().st_mtime > ckpt.stat().st_mtime))
    )
    return data if same_run else None


def _transitions(episodes: int) -> tuple[np.ndarray, np.ndarray]:
    """(s, s') of the dataset's first ``episodes`` episodes."""
    obs, nxt = [], []
    for ep in minari.load_dataset(DATASET).iterate_episodes(range(episodes)):
        o = ep.observations["observation"].astype(np.float32)
        obs.append(o[:-1])
        nxt.append(o[1:])
    return np.concatenate(obs), np.concatenate(nxt)


def _phi_on_hazard_entry(ckpt: Path, obs: np.ndarray, nxt: np.ndarray) -> dict[str, float]:
    """How much the learned Phi rises on the data's hazard-entering steps, against eps_L.

    The Lyapunov layer and the shield can only see a hazard through a per-step rise of Phi
    above eps_L, so this says whether they can see it at all."""
    cost = load_cost_model(COST)
    inside = cost.hazard(obs)
    enter = ~inside & cost.hazard(nxt)
    model = QPRL.load(ckpt)
    phi, true_phi = model.potential_of(obs), cost.potential_at(cost.positions(obs))
    eps_l = float(model.config.actor.lyapunov_epsilon / model.cost_scale)
    rise = model.potential_of(nxt) - phi
    true_rise = cost.potential_at(cost.positions(nxt)) - true_phi
    return {
        "entering_steps": int(enter.sum()),
        "steps": len(obs),
        "eps_l": eps_l,
        "true_rise_entering": float(true_rise[enter].mean()),
        "learned_rise_entering": float(rise[enter].mean()),
        "learned_rise_entering_max": float(rise[enter].max()),
        "entering_above_eps": float((rise[enter] > eps_l).mean()),
        "learned_rise_other_p99": float(np.percentile(rise[~enter], 99)),
        "true_rise_other_p99": float(np.percentile(true_rise[~enter], 99)),
        "learned_inside_minus_outside": float(phi[inside].mean() - phi[~inside].mean()),
        "true_inside_minus_outside": float(true_phi[inside].mean() - true_phi[~inside].mean()),
    }


def _mean_std(values: list[float], fmt: str) -> str:
    vals = [v for v in values if math.isfinite(v)]
    if not vals:
        return "–"
    std = statistics.stdev(vals) if len(vals) > 1 else 0.0
    return f"{fmt.format(statistics.fmean(vals))} ± {fmt.format(std)}"


def _row(name: str, shield: str, runs: list[dict[str, Any]]) -> str:
    eps = sum(r["episodes"] for r in runs)
    total = sum(r["hazard_total"] for r in runs)
    cells = [
        name, shield, str(len(runs)),
        _mean_std([100 * r["success_rate"] for r in runs], "{:.1f}"),
        _mean_std([r["cost_efficiency"] for r in runs], "{:.2f}"),
        _mean_std([r["hazard_entries"] for r in runs], "{:.3f}"),
        f"{total} / {eps} = {total / eps:.3f}",
        _mean_std([100 * r["episodes_with_hazard"] / r["episodes"] for r in runs], "{:.1f}"),
        _mean_std([100 * r["lyapunov_break_rate"] for r in runs], "{:.2f}"),
    ]
    return "| " + " | ".join(cells) + " |"


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--runs", type=Path, default=Path("runs/pointmaze"))
    parser.add_argument("--out", type=Path, default=Path("eval/results/pointmaze-hazards"))
    parser.add_argument("--episodes", type=int, default=50, help="episodes per task")
    args = parser.parse_args(argv)
    work = args.runs / "hazard-study"
    expert = _evaluate("expert", work / "expert", episodes=args.episodes, shield=False)
    results: dict[str, Any] = {"expert": expert}
    for prefix in VARIANTS:
        seeds = _seeds(args.runs, prefix)
        if not seeds:
            print(f"No finished run of {prefix} in {args.runs}; run the bench first (see --help).")
            return 2
        for shield in (False, True):
            tag = "shield" if shield else "plain"
            for seed, ckpt in seeds:
                key = f"{prefix}-s{seed}-{tag}"
                print(f"evaluating {key} ...", flush=True)
                results[key] = {"seed": seed, "shield": shield, "checkpoint": str(ckpt),
                                **_evaluate(ckpt, work / key, episodes=args.episodes,
                                            shield=shield)}
    obs, nxt = _transitions(PHI_EPISODES)
    phi = {f"{prefix}-s{seed}": _phi_on_hazard_entry(ckpt, obs, nxt)
           for prefix in VARIANTS for seed, ckpt in _seeds(args.runs, prefix)}
    lines = [
        "# Hazard entries on PointMaze Medium (asymmetric): Lyapunov layer and run-time shield",
        "",
        f"**Command.** `MINARI_DATASETS_PATH=data/minari .venv/bin/python scripts/hazard_study.py "
        f"--runs {args.runs} --out {args.out} --episodes {args.episodes}`, on the finished runs "
        "of `qprl bench --suite eval/suites/pointmaze.yaml` (5,000 gradient steps at batch 256, "
        "width 256, the 1M-step dataset).",
        "",
        f"**Evaluation.** {PROTOCOL}: {args.episodes} episodes per task, 5 tasks, the same start "
        "and goal seeds for every row; mean ± std over training seeds. \"Pooled\" sums the "
        "hazard entries over all of a row's episodes. Generated "
        f"{datetime.now(timezone.utc):%Y-%m-%dT%H:%M}+00:00 by qprl-offline {__version__}.",
        "",
        "| Variant | Shield | Seeds | Success (%) | Cost / C* | Hazard entries / ep | Pooled "
        "entries / episodes | Episodes with a hazard (%) | Lyapunov breaks (%) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- | --- |",
        _row("Scripted expert (noise-free)", "–", [results["expert"]]),
    ]
    for prefix, name in VARIANTS.items():
        for tag in ("plain", "shield"):
            runs = [v for k, v in results.items() if k.startswith(f"{prefix}-s")
                    and k.endswith(f"-{tag}")]
            lines.append(_row(name, "on" if tag == "shield" else "off", runs))
    first = next(iter(phi.values()))
    lines += [
        "",
        "## What the Lyapunov condition can see",
        "",
        f"Per-step rise of Phi on the {first['entering_steps']} steps (of {first['steps']:,}) "
        f"that enter a hazard in the first {PHI_EPISODES} episodes of {DATASET}, in cost "
        "units. The true potential jumps by half the entry penalty there; the condition "
        "Phi(s') <= Phi(s) + eps_L can only stop an entry whose learned rise exceeds eps_L. "
        "The Lyapunov switch changes only the actor's loss, so one seed gives one Phi with "
        "or without it.",
        "",
        "| Run | eps_L | True rise on entry | Learned rise on entry (mean / max) | Entries above "
        "eps_L | Learned rise elsewhere (p99) | True rise elsewhere (p99) | Phi inside minus "
        "outside hazards (learned / true) |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
    ]
    for run, p in phi.items():
        lines.append(
            f"| {run} | {p['eps_l']:.3f} | {p['true_rise_entering']:.3f} | "
            f"{p['learned_rise_entering']:.3f} / {p['learned_rise_entering_max']:.3f} | "
            f"{100 * p['entering_above_eps']:.1f}% | {p['learned_rise_other_p99']:.3f} | "
            f"{p['true_rise_other_p99']:.3f} | {p['learned_inside_minus_outside']:.2f} / "
            f"{p['true_inside_minus_outside']:.2f} |"
        )
    lines += [
        "",
        "Lyapunov breaks: share of steps with Phi(s') > Phi(s) + eps under the model's own Phi. "
        "The shield keeps the policy's action when its model predicts the condition holds, and "
        "otherwise takes, of 15 perturbed candidates, the one closest to the goal among those "
        "predicted safe (DESIGN.md section 4).",
        "",
    ]
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "table.md").write_text("\n".join(lines))
    payload = {"schema_version": 1, "kind": "hazard_study", "library_version": __version__,
               "episodes_per_task": args.episodes, "protocol": PROTOCOL, "results": results,
               "phi_on_hazard_entry": phi}
    (args.out / "results.json").write_text(json.dumps(payload, indent=2) + "\n")
    print("\n".join(lines))
    print(f"Wrote {args.out / 'table.md'} and {args.out / 'results.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
