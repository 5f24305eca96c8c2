"""How much of a training step goes to drawing its batch.

Builds a synthetic dataset of ~1M transitions as `FlatTransitions`, then times, per batch size:

- the sampler: one train-stream batch exactly as `GoalDataModule`'s loader makes it (a per-batch
  seeded generator, goal mixture, trajectory costs, lifting, `GoalBatch.from_numpy`);
- a reference training step in the same process: a 3-hidden-layer MLP encoder (width 256) over
  the four state batches a QPRL step encodes (s, s', goals, random goals), a quadratic loss,
  backward and an Adam step.

It prints the medians and their ratio; the target is a sampler under 5% of a step.
With ``--dataset ID`` it samples a real dataset instead, through ``GoalDataModule``: from its
memory-mapped flat copy (what training uses) and from an in-memory copy of the same arrays,
checking that both give the same batches.

    .venv/bin/python scripts/bench_sampler.py
    .venv/bin/python scripts/bench_sampler.py --batch-sizes 256 1024 4096 --threads 1
    .venv/bin/python scripts/bench_sampler.py --dataset qprl/pointmaze-medium-asym-v0
"""

from __future__ import annotations

import argparse
import statistics
import time
from collections.abc import Callable

import numpy as np
import torch

from qprl_offline.data.batch import GOAL_BATCH_FIELDS
from qprl_offline.data.datamodule import GoalBatchStream, GoalDataModule
from qprl_offline.data.goal_sampler import FlatTransitions, GoalSampler, GoalSamplingConfig

TARGET_RATIO = 0.05  # the sampler may cost at most this share of one training step


def synthetic_transitions(
    num_transitions: int, mean_episode: int, obs_dim: int, act_dim: int, goal_dim: int, seed: int
) -> FlatTransitions:
    """Random episodes (lengths spread around `mean_episode`) summing to `num_transitions`."""
    rng = np.random.default_rng(seed)
    lengths = []
    remaining = num_transitions
    while remaining > 0:
        t = int(min(remaining, rng.integers(mean_episode // 2, 3 * mean_episode // 2 + 1)))
        lengths.append(t)
        remaining -= t
    num_states = num_transitions + len(lengths)
    obs = rng.normal(size=(num_states, obs_dim)).astype(np.float32)
    return FlatTransitions(
        observations=obs,
        actions=rng.uniform(-1, 1, size=(num_states, act_dim)).astype(np.float32),
        costs=rng.uniform(0.5, 2.0, size=num_states).astype(np.float32),
        episode_lengths=lengths,
        achieved_goals=obs[:, :goal_dim],
    )


def in_memory(data: FlatTransitions) -> FlatTransitions:
    """The same transitions with every array copied into RAM (the loader before mapping)."""
    assert data.achieved_goals is not None
    return FlatTransitions(np.array(data.observations), np.array(data.actions),
                           np.array(data.costs), data.episode_lengths,
                           achieved_goals=np.array(data.achieved_goals),
                           episode_ids=data.episode_ids,
                           hazard_entries=np.array(data.hazard_entries))


def samplers(args: argparse.Namespace) -> dict[str, GoalSampler]:
    """The samplers to time, by the name of the storage they read."""
    if args.dataset:
        dm = GoalDataModule(args.dataset, seed=args.seed)
        dm.setup()
        data = dm.train_transitions
        print(f"{args.dataset}: {data}")
        return {name: GoalSampler(arrays, dm.sampling, dm.goal_dims, dm.goal_template)
                for name, arrays in (("mapped", data), ("in RAM", in_memory(data)))}
    data = synthetic_transitions(
        args.transitions, args.episode_length, args.obs_dim, args.act_dim, args.goal_dim, args.seed
    )
    print(f"synthetic: {data}")
    return {"in RAM": GoalSampler(data, GoalSamplingConfig(), goal_dims=list(range(args.goal_dim)))}


def median_seconds(fn: Callable[[], object], repeats: int, warmup: int) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def reference_step(obs_dim: int, act_dim: int, hidden: int, layers: int, latent: int):
    """A plain PyTorch stand-in for one QPRL-sized update, measured beside the sampler."""
    dims = [obs_dim] + [hidden] * layers
    blocks: list[torch.nn.Module] = []
    for a, b in zip(dims[:-1], dims[1:], strict=True):
        blocks += [torch.nn.Linear(a, b), torch.nn.ReLU()]
    encoder = torch.nn.Sequential(*blocks, torch.nn.Linear(hidden, latent))
    head = torch.nn.Linear(latent + act_dim, latent)
    params = list(encoder.parameters()) + list(head.parameters())
    optimizer = torch.optim.Adam(params, lr=1e-4)

    def step(batch) -> None:
        n = batch.batch_size
        states = torch.cat(
            [batch.observations, batch.next_observations, batch.goals, batch.random_goals]
        )
        z = encoder(states)
        z_s, z_next, z_g, z_r = z[:n], z[n : 2 * n], z[2 * n : 3 * n], z[3 * n :]
        pred = head(torch.cat([z_s, batch.actions], dim=1))
        dist = (z_g - z_s).pow(2).sum(1)
        loss = (
            (pred - z_next).pow(2).sum(1).mean()
            + (dist - batch.goal_costs).pow(2).mean()
            - (z_r - z_s).pow(2).sum(1).clamp(max=10.0).mean()
        )
        optimizer.zero_grad(set_to_none=True)
        loss.backward()
        optimizer.step()

    return step


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--transitions", type=int, default=1_000_000, help="dataset size")
    parser.add_argument("--episode-length", type=int, default=500, help="mean episode length")
    parser.add_argument("--obs-dim", type=int, default=4, help="observation dims (PointMaze: 4)")
    parser.add_argument("--act-dim", type=int, default=2, help="action dims")
    parser.add_argument("--goal-dim", type=int, default=2, help="goal dims (lifted into obs)")
    parser.add_argument("--batch-sizes", type=int, nargs="+", default=[256, 1024])
    parser.add_argument("--hidden", type=int, default=256, help="MLP width of the reference")
    parser.add_argument("--layers", type=int, default=3, help="hidden layers of the reference")
    parser.add_argument("--latent", type=int, default=128, help="encoder output width")
    parser.add_argument("--repeats", type=int, default=100, help="timed repeats per measurement")
    parser.add_argument(
        "--threads", type=int, default=None, help="torch threads (default: torch's)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--dataset", default=None,
                        help="a Minari dataset id to sample instead of synthetic data")
    args = parser.parse_args(argv)
    if args.threads:
        torch.set_num_threads(args.threads)

    start = time.perf_counter()
    by_storage = samplers(args)
    build_s = time.perf_counter() - start
    first = next(iter(by_storage.values()))
    obs_dim, act_dim = first.transitions.obs_dim, first.transitions.action_dim
    print(
        f"loaded in {build_s:.2f} s; torch {torch.__version__}, "
        f"{torch.get_num_threads()} thread(s); medians of {args.repeats} repeats"
    )
    names = list(by_storage)
    print(f"{'batch':>6} " + " ".join(f"{n + ' ms':>11}" for n in names)
          + f" {'step ms':>9} {'sampler/step':>13}  (target < {TARGET_RATIO:.0%})")
    worst = 0.0
    for batch_size in args.batch_sizes:
        streams = {n: GoalBatchStream(sampler, batch_size, 1, args.seed, 0, lambda: (0, 0, 0))
                   for n, sampler in by_storage.items()}
        reference = streams[names[0]].batch_at(0, 0, 7)
        for stream in streams.values():  # the storage must not change a single number
            other = stream.batch_at(0, 0, 7)
            assert all(torch.equal(getattr(reference, f), getattr(other, f))
                       for f in GOAL_BATCH_FIELDS), "storages give different batches"
        sample_s = {}
        for n, stream in streams.items():
            counter = iter(range(10**9))
            sample_s[n] = median_seconds(
                lambda stream=stream, counter=counter: stream.batch_at(0, 0, next(counter)),
                args.repeats,
                warmup=5,
            )
        step = reference_step(obs_dim, act_dim, args.hidden, args.layers, args.latent)
        step_s = median_seconds(lambda step=step, batch=reference: step(batch), args.repeats,
                                warmup=5)
        ratio = max(sample_s.values()) / step_s
        worst = max(worst, ratio)
        print(f"{batch_size:>6} " + " ".join(f"{sample_s[n] * 1e3:>11.3f}" for n in names)
              + f" {step_s * 1e3:>9.2f} {ratio:>12.2%}")
    verdict = "meets" if worst < TARGET_RATIO else "MISSES"
    print(f"worst ratio {worst:.2%}: {verdict} the {TARGET_RATIO:.0%} target")
    return 0 if worst < TARGET_RATIO else 1


if __name__ == "__main__":
    raise SystemExit(main())
