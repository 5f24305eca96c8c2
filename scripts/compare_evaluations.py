"""Compare two trees of evaluation results episode by episode (a behaviour check).

A change meant to keep behaviour (a refactor) must give the same numbers: run the same
fixed-seed commands before and after it, e.g. ``qprl demo --quick`` and
``qprl bench --suite eval/suites/refactor-check.yaml``, then

    python scripts/compare_evaluations.py BEFORE_DIR AFTER_DIR

Every ``results.json`` written by ``qprl eval`` under BEFORE_DIR is matched with the file at
the same relative path under AFTER_DIR; their episodes (success, length, cost, C*, hazard
entries, Lyapunov counts, start and goal), summaries and diagnostics must be equal to the
last bit. Timings, creation times and paths are left out. Exits 1 on any difference.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

COMPARED = ("overall", "tasks", "random_goals", "reference", "diagnostics", "episodes",
            "cost_model", "protocol")


def numbers(path: Path) -> dict[str, Any]:
    data = json.loads(path.read_text())
    out = {k: data.get(k) for k in COMPARED}
    if isinstance(out["cost_model"], dict):
        out["cost_model"] = {k: v for k, v in out["cost_model"].items() if k != "library_version"}
    return out


def differences(a: Any, b: Any, where: str = "") -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for key in sorted(set(a) | set(b)):
            out += differences(a.get(key), b.get(key), f"{where}.{key}")
        return out
    if isinstance(a, list) and isinstance(b, list) and len(a) == len(b):
        return [d for i, (x, y) in enumerate(zip(a, b, strict=True))
                for d in differences(x, y, f"{where}[{i}]")]
    return [] if a == b else [f"{where}: {a!r} != {b!r}"]


def evaluation_files(root: Path) -> dict[str, Path]:
    found = {}
    for path in sorted(root.rglob("results.json")):
        try:
            kind = json.loads(path.read_text()).get("kind")
        except (OSError, json.JSONDecodeError, AttributeError):
            continue
        if kind == "evaluation":
            found[str(path.relative_to(root))] = path
    return found


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("before", type=Path)
    p.add_argument("after", type=Path)
    args = p.parse_args(argv)
    before, after = evaluation_files(args.before), evaluation_files(args.after)
    if not before:
        print(f"No evaluation results.json under {args.before}.")
        return 1
    bad = 0
    for rel, path in before.items():
        if rel not in after:
            print(f"MISSING  {rel}")
            bad += 1
            continue
        old, new = numbers(path), numbers(after[rel])
        # A protocol's keys may be regrouped between versions; compare the ones both name.
        shared = set(old["protocol"] or {}) & set(new["protocol"] or {})
        old["protocol"] = {k: v for k, v in (old["protocol"] or {}).items() if k in shared}
        new["protocol"] = {k: v for k, v in (new["protocol"] or {}).items() if k in shared}
        diff = differences(old, new)
        episodes = len(json.loads(path.read_text()).get("episodes") or [])
        print(f"{'same' if not diff else 'DIFFERENT':<9}{rel} ({episodes} episodes)")
        for line in diff[:10]:
            print(f"    {line}")
        bad += bool(diff)
    for rel in sorted(set(after) - set(before)):
        print(f"EXTRA    {rel}")
    print(f"{len(before) - bad} of {len(before)} evaluations identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
