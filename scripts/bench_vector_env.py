"""Evaluation throughput with the envs in this process (SyncVectorEnv), one process each
(AsyncVectorEnv), or the episodes split over worker processes that each step their own envs
in-process (``workers``: one per core), for one checkpoint and its protocol.

Each call builds its evaluation context afresh, as `qprl eval` does, so the C* of its
episodes are computed within it (FetchPush: one expert rollout per episode, in a worker
process when the envs are in processes) and the episode loop's time includes them.

Rounds alternate the modes, so all see the same machine load. Per mode it prints the
median and range over rounds of episodes/s and env steps/s inside the episode loop, and of
the whole call (processes started and stopped included), then each mode's ratio to sync.
The policy acts in one batched call per vector step on one torch thread: in this process
for sync and async, in each worker for workers (``--num-envs`` envs per worker).

    .venv/bin/python scripts/bench_vector_env.py CKPT [--episodes 4] [--num-envs 8]
"""

from __future__ import annotations

import argparse
import statistics
import time

from qprl_offline.evaluation.context import context_for_checkpoint, load_checkpoint
from qprl_offline.evaluation.evaluator import evaluate
from qprl_offline.evaluation.policies import ModelPolicy
from qprl_offline.evaluation.vector_envs import choose_mode
from qprl_offline.evaluation.workers import choose_workers
from qprl_offline.families.envs import make_env

MODES = {"sync": ("sync", 1), "async": ("async", 1), "workers": ("sync", "auto")}
"""Each mode's (vector_mode, workers) for ``evaluate``."""


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("checkpoint")
    parser.add_argument("--protocol", default=None, help="default: the dataset's own")
    parser.add_argument("--episodes", type=int, default=4, help="episodes per task")
    parser.add_argument("--num-envs", type=int, default=8)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args(argv)
    loaded = load_checkpoint(args.checkpoint)
    policy = ModelPolicy(loaded.model)
    rates: dict[str, dict[str, list[float]]] = {
        m: {"episodes/s": [], "steps/s": [], "episodes/s, whole call": []} for m in MODES}
    for _ in range(args.rounds):
        for mode, (vector_mode, workers) in MODES.items():
            # A fresh context per call, as `qprl eval` has: its C* are computed, not cached.
            context = context_for_checkpoint(loaded, args.protocol)
            start = time.perf_counter()
            result = evaluate(policy, context, episodes=args.episodes, random_goals=0,
                              num_envs=args.num_envs, vector_mode=vector_mode,
                              workers=workers, diagnostics=False, record_trajectories=False)
            whole = time.perf_counter() - start
            env_kwargs = context.eval_env_kwargs()
            context.close()
            rates[mode]["episodes/s"].append(result.timing["episodes_per_s"])
            rates[mode]["steps/s"].append(result.timing["steps_per_s"])
            rates[mode]["episodes/s, whole call"].append(result.timing["episodes"] / whole)
    probe = make_env(loaded.env_id, env_kwargs)
    auto = choose_mode("auto", probe, args.num_envs)
    probe.close()
    episodes = int(result.timing["episodes"])
    print(f"{loaded.env_id}: {episodes} episodes per call, {args.num_envs} envs per process, "
          f"{choose_workers('auto', episodes)} workers, {args.rounds} rounds; "
          "median [min, max]")
    for what in rates["sync"]:
        cells, ratios = [], []
        sync = statistics.median(rates["sync"][what])
        for mode, values in ((m, rates[m][what]) for m in MODES):
            cells.append(f"{mode} {statistics.median(values):8.1f} "
                         f"[{min(values):.1f}, {max(values):.1f}]")
            if mode != "sync":
                ratios.append(f"{mode}/sync {statistics.median(values) / sync:.2f}x")
        print(f"  {what:<24} " + "   ".join(cells) + "   " + "   ".join(ratios))
    print(f"  --vector auto chooses {auto} here, for --workers 1")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
