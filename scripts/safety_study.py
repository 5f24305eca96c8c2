"""Does the safety layer avoid hazards? Hazard entries with and without the constraint-cost
critic Q_c, per policy, on one maze.

    MINARI_DATASETS_PATH=data/minari .venv/bin/python scripts/safety_study.py \\
        --critic runs/constraint-critic-pointmaze-medium/checkpoints/last.ckpt \\
        --policy QPRL=runs/headline/qprl-medium-asym-s0/checkpoints/last.ckpt \\
        --policy "QPRL (Q_c layer)=runs/qprl-qc/checkpoints/last.ckpt" \\
        --policy GCBC=runs/headline/gcbc-medium-asym-s0/checkpoints/last.ckpt \\
        [--episodes 20] [--delta 0.05] --out eval/results/safety-medium

Every policy is evaluated on the protocol's tasks (``--episodes`` per task) four ways: alone,
behind the Q_c shield, along the hazard-free oracle route, and along that route behind the
shield; the scripted expert (the data's own behaviour) is the reference. The table gives
hazard entries per episode, the share of episodes with an entry, the shield's intervention
rate, success and cost / C*. Each evaluation's report goes under ``--out``/runs/.
"""

from __future__ import annotations

import argparse
import json
import math
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from qprl_offline.cli.evaluate import evaluate_checkpoint
from qprl_offline.evaluation.shield import ShieldConfig
from qprl_offline.version import __version__

METRICS = ("hazard_entries", "hazard_episode_share", "shield_intervention_rate",
           "success_rate", "cost_efficiency")
HEADER = ("Entries / ep", "Episodes with an entry", "Shield interventions", "Success",
          "Cost / C*")


def _variants(route: float) -> dict[str, dict[str, Any]]:
    return {
        "alone": {},
        "shield": {"shield": True},
        "safe route": {"oracle_route": route, "avoid_hazards": True},
        "safe route + shield": {"oracle_route": route, "avoid_hazards": True, "shield": True},
    }


def _row(label: str, overall: dict[str, Any]) -> str:
    cells = []
    for key in METRICS:
        value = overall.get(key)
        if value is None or (isinstance(value, float) and math.isnan(value)):
            cells.append("–")
        elif key in ("hazard_episode_share", "shield_intervention_rate", "success_rate"):
            cells.append(f"{100 * value:.1f}%")
        else:
            cells.append(f"{value:.2f}")
    return f"| {label} | " + " | ".join(cells) + " |"


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="minutes")


def _finished(run: Path, checkpoint: str | None, episodes: int) -> dict[str, Any] | None:
    """A finished evaluation of the same checkpoint and episode count in ``run``, if any (a
    rerun adds policies without repeating the others)."""
    from qprl_offline.errors import QPRLError
    from qprl_offline.evaluation.report import load_results

    try:
        data = load_results(run / "results.json")
    except QPRLError:
        return None
    same = data.get("protocol", {}).get("episodes_per_task") == episodes and (
        checkpoint is None or Path(data.get("checkpoint") or "") == Path(checkpoint).resolve()
        or data.get("checkpoint") == checkpoint)
    return data.get("overall") if same else None


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--critic", required=True, help="constraint-critic checkpoint (the shield)")
    ap.add_argument("--policy", action="append", required=True, metavar="LABEL=CKPT")
    ap.add_argument("--protocol", default=None)
    ap.add_argument("--cost", default=None,
                    help="cost config for the scripted expert (default: the critic's data)")
    ap.add_argument("--episodes", type=int, default=20, help="episodes per task")
    ap.add_argument("--delta", type=float, default=0.05)
    ap.add_argument("--route", type=float, default=1.0, help="oracle route waypoint spacing")
    ap.add_argument("--out", required=True)
    args = ap.parse_args()
    out = Path(args.out)
    shield = ShieldConfig(delta=args.delta)
    rows: dict[str, dict[str, Any]] = {}
    common = {"protocol": args.protocol, "episodes": args.episodes, "random_goals": 0,
              "reference": False, "figures": False}
    policies = [p.split("=", 1) for p in args.policy]
    for label, ckpt in policies:
        for variant, opts in _variants(args.route).items():
            name = f"{label} {variant}"
            run = out / "runs" / name.replace(" ", "-").replace("/", "-").lower()
            overall = _finished(run, ckpt, args.episodes)
            if overall is None:
                result, _ = evaluate_checkpoint(
                    ckpt, run, shield_critic=args.critic if opts.get("shield") else None,
                    shield_config=shield, oracle_route=opts.get("oracle_route"),
                    avoid_hazards=bool(opts.get("avoid_hazards")), **common)
                overall = result.overall()
            rows[name] = {"checkpoint": ckpt, "variant": variant, "overall": overall}
            print(_row(name, overall), flush=True)
    cost = args.cost
    if cost is None:
        from qprl_offline.evaluation.context import load_checkpoint

        spec = load_checkpoint(args.critic).model.spec
        cost_file = out / "cost.json"
        out.mkdir(parents=True, exist_ok=True)
        cost_file.write_text(json.dumps(spec["cost_model"]))
        cost = str(cost_file)
    for variant, opts in (("alone", {}), ("shield", {"shield": True})):
        run = out / "runs" / f"expert-{variant}"
        overall = _finished(run, None, args.episodes)
        if overall is None:
            result, _ = evaluate_checkpoint(
                "expert", run, cost=cost,
                shield_critic=args.critic if opts.get("shield") else None, shield_config=shield,
                **common)
            overall = result.overall()
        rows[f"scripted expert {variant}"] = {"variant": variant, "overall": overall}
        print(_row(f"scripted expert {variant}", overall), flush=True)
    lines = [
        "# Hazard entries with and without the constraint-cost critic",
        "",
        f"Shield: `{args.critic}`, delta {args.delta}, {shield.candidates} candidates; "
        f"{args.episodes} episodes per task; hazard-free oracle route with waypoints "
        f"{args.route} apart. Generated {_now()} by qprl-offline {__version__} "
        "(`scripts/safety_study.py`).",
        "",
        "| Policy | " + " | ".join(HEADER) + " |",
        "|---" * (len(HEADER) + 1) + "|",
        *(_row(name, r["overall"]) for name, r in rows.items()),
        "",
    ]
    out.mkdir(parents=True, exist_ok=True)
    (out / "table.md").write_text("\n".join(lines))
    (out / "results.json").write_text(json.dumps({
        "kind": "safety_study", "library_version": __version__, "critic": args.critic,
        "delta": args.delta, "episodes_per_task": args.episodes, "route": args.route,
        "rows": rows}, indent=2, default=lambda v: None))
    print(f"wrote {out / 'table.md'}")


if __name__ == "__main__":
    main()
