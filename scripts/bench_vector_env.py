"""Evaluation throughput with the envs in this process (SyncVectorEnv) or one process each
(AsyncVectorEnv), for one checkpoint and its protocol.

Each call builds its evaluation context afresh, as `qprl eval` does, so the C* of its
episodes are computed within it (FetchPush: one expert rollout per episode, in a worker
process when the envs are in processes) and the episode loop's time includes them.

Rounds alternate the two modes, so both see the same machine load. Per mode it prints the
median and range over rounds of episodes/s and env steps/s inside the episode loop, and of
the whole call (worker processes started and stopped included), then the async/sync ratios.
The policy always acts in this process, one batched call per vector step, with one torch
thread.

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
from qprl_offline.families.envs import make_env

VECTOR_MODES = ("sync", "async")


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
        m: {"episodes/s": [], "steps/s": [], "episodes/s, whole call": []} for m in VECTOR_MODES}
    for _ in range(args.rounds):
        for mode in VECTOR_MODES:
            # A fresh context per call, as `qprl eval` has: its C* are computed, not cached.
            context = context_for_checkpoint(loaded, args.protocol)
            start = time.perf_counter()
            result = evaluate(policy, context, episodes=args.episodes, random_goals=0,
                              num_envs=args.num_envs, vector_mode=mode, diagnostics=False,
                              record_trajectories=False)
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
    print(f"{loaded.env_id}: {episodes} episodes per call, {args.num_envs} envs, "
          f"{args.rounds} rounds; median [min, max]")
    for what in rates["sync"]:
        cells = []
        for mode in VECTOR_MODES:
            values = rates[mode][what]
            cells.append(f"{mode} {statistics.median(values):8.1f} "
                         f"[{min(values):.1f}, {max(values):.1f}]")
        ratio = statistics.median(rates["async"][what]) / statistics.median(rates["sync"][what])
        print(f"  {what:<24} " + "   ".join(cells) + f"   async/sync {ratio:.2f}x")
    print(f"  --vector auto chooses {auto} here")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
