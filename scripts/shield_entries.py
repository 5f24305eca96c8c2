"""Why does a shield let a hazard entry through? Q_c on the logged data, and on the steps
before each entry of a shielded evaluation.

    MINARI_DATASETS_PATH=data/minari .venv/bin/python scripts/shield_entries.py \\
        --policy runs/pointmaze-safety/qprl-large-asym-s0/checkpoints/last.ckpt \\
        --critic runs/pointmaze-safety/qprl-qc-large-asym-s0/checkpoints/last.ckpt \\
        --protocol eval/pointmaze-large.yaml [--episodes 4] [--delta 0.05] [--window 12]

Part 1 scores the logged action of dataset steps with the critic: steps k before a logged
entry against steps more than 100 from any (the AUC and the share above delta, per k). Part 2
runs the policy behind the shield (one env, so steps are in order) and prints, for each entry,
the position and speed (PointMaze: observation dims 2-3) just before it, and the Q_c of the
executed actions over the ``--window`` steps before, with the steps the shield changed. A
critic that separates the logged entries but scores the executed actions near delta at an
entry is off the data's support there.
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np

from qprl_offline.evaluation.context import context_for_checkpoint, load_checkpoint
from qprl_offline.evaluation.evaluator import evaluate
from qprl_offline.evaluation.policies import ModelPolicy
from qprl_offline.evaluation.shield import ShieldConfig, ShieldedPolicy

STEPS_BEFORE = (0, 1, 2, 5, 10, 20, 40)
SAFE_GAP = 100
"""Steps from the nearest entry (same trajectory) beyond which a logged step counts as safe."""


def steps_to_entry(transitions: Any) -> np.ndarray:
    """(N,) steps from each state to the next hazard entry of its episode (large if none)."""
    t = transitions
    out = np.full(t.num_states, np.iinfo(np.int64).max // 2, dtype=np.int64)
    for entry in np.flatnonzero(t.hazard_entries):
        lo = max(int(t.episode_start[entry]), entry - SAFE_GAP - 1)
        span = np.arange(lo, entry + 1)
        out[span] = np.minimum(out[span], entry - span)
    return out


def logged_separation(critic: Any, t: Any, dataset_id: str, delta: float,
                      seed: int) -> list[str]:
    valid = t.valid_indices
    gap = steps_to_entry(t)[valid]
    rng = np.random.default_rng(seed)
    safe = rng.choice(valid[gap > SAFE_GAP], size=min(20000, int((gap > SAFE_GAP).sum())),
                      replace=False)
    q_safe = critic.constraint_values(t.observations[safe], t.actions[safe]).reshape(-1)
    lines = [f"Logged steps of {dataset_id}: {int(t.hazard_entries.sum())} entries. Safe steps "
             f"(> {SAFE_GAP} from an entry): Q_c median {np.median(q_safe):.3f}, p99 "
             f"{np.percentile(q_safe, 99):.3f}.", "",
             "| Steps before the entry | Steps | Q_c median | AUC against safe steps | "
             f"Share above delta {delta} |", "| --- | --- | --- | --- | --- |"]
    reference = np.sort(q_safe)
    for k in STEPS_BEFORE:
        rows = valid[gap == k]
        if not len(rows):
            continue
        q = critic.constraint_values(t.observations[rows], t.actions[rows]).reshape(-1)
        # AUC = P(Q_c of a step k before an entry > Q_c of a safe step), ties counted half
        below = np.searchsorted(reference, q, side="left")
        ties = np.searchsorted(reference, q, side="right") - below
        auc = float(np.mean((below + 0.5 * ties) / len(reference)))
        lines.append(f"| {k} | {len(rows)} | {np.median(q):.3f} | {auc:.3f} | "
                     f"{np.mean(q > delta):.2f} |")
    return lines


class _Recorder:
    """The shielded policy, recording each executed action's Q_c and whether it was changed."""

    def __init__(self, shielded: ShieldedPolicy) -> None:
        self.shielded = shielded
        self.steps: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []

    def __getattr__(self, name: str) -> Any:
        return getattr(self.shielded, name)

    def act(self, observation: np.ndarray, desired_goal: np.ndarray) -> np.ndarray:
        action = np.asarray(self.shielded.act(observation, desired_goal))
        q = self.shielded.critic.constraint_values(observation, action[:, None]).reshape(-1)
        self.steps.append((np.array(observation), q, self.shielded.interventions.copy()))
        return action


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--policy", required=True, help="checkpoint of the shielded policy")
    parser.add_argument("--critic", required=True, help="checkpoint holding Q_c")
    parser.add_argument("--protocol", required=True)
    parser.add_argument("--episodes", type=int, default=4, help="episodes per task")
    parser.add_argument("--delta", type=float, default=0.05)
    parser.add_argument("--window", type=int, default=12)
    parser.add_argument("--entries", type=int, default=10, help="entries to print")
    args = parser.parse_args()

    from qprl_offline.data.datamodule import GoalDataModule

    policy, critic = load_checkpoint(args.policy), load_checkpoint(args.critic)
    dataset_id = str(critic.dataset_id)
    dm = GoalDataModule(dataset_id, batch_size=1)
    dm.setup()
    logged = dm.train_transitions
    print(f"# Q_c of {args.critic}\n")
    print("\n".join(logged_separation(critic.model, logged, dataset_id, args.delta, seed=0)))
    entry_rows = np.flatnonzero(logged.hazard_entries)
    logged_from = logged.observations[entry_rows]  # the state each logged entry starts from

    recorder = _Recorder(ShieldedPolicy(ModelPolicy(policy.model), critic.model,
                                        ShieldConfig(delta=args.delta)))
    context = context_for_checkpoint(policy, args.protocol)
    result = evaluate(recorder, context, episodes=args.episodes, random_goals=0, num_envs=1,
                      vector_mode="sync", diagnostics=False, record_trajectories=False)
    obs = np.concatenate([s[0] for s in recorder.steps])
    q = np.concatenate([s[1] for s in recorder.steps])
    changed = np.concatenate([s[2] for s in recorder.steps])
    lengths = [e.length for e in result.episodes]
    starts = np.cumsum([0, *lengths[:-1]])
    inside = policy.cost_model.hazard(obs)
    entries = [s + i for s, n in zip(starts, lengths, strict=True)
               for i in np.flatnonzero(inside[s + 1:s + n] & ~inside[s:s + n - 1]) + 1]
    success = np.mean([e.success for e in result.episodes])
    print(f"\n# Shielded evaluation of {args.policy} (delta {args.delta})\n")
    print(f"{len(result.episodes)} episodes, {len(obs)} steps, success {100 * success:.0f}%, "
          f"{len(entries)} entries, shield changed {100 * changed.mean():.1f}% of actions.\n")
    for e in entries[:args.entries]:
        window = slice(max(0, e - args.window), e)
        print(f"- entry at step {e}: position {_numbers(obs[e, :2])}, from "
              f"{_numbers(obs[e - 1, :2])} at speed {np.linalg.norm(obs[e - 1, 2:4]):.2f}; Q_c "
              f"of the executed actions {_numbers(q[window])}; shield changed "
              f"{''.join(str(int(c)) for c in changed[window])}; "
              f"{_support(logged_from, obs[e - 1])}")


def _support(logged_from: np.ndarray, state: np.ndarray, radius: float = 0.25) -> str:
    """How many logged entries start within ``radius`` of ``state``'s position, how fast."""
    near = np.linalg.norm(logged_from[:, :2] - state[:2], axis=1) <= radius
    if not near.any():
        return f"no logged entry starts within {radius} of it"
    speeds = np.linalg.norm(logged_from[near, 2:4], axis=1)
    return (f"{int(near.sum())} logged entries start within {radius} of it, at speed "
            f"{speeds.min():.2f}-{speeds.max():.2f} (median {np.median(speeds):.2f})")


def _numbers(values: np.ndarray) -> str:
    return "[" + ", ".join(f"{v:.2f}" for v in np.asarray(values, dtype=np.float64)) + "]"

if __name__ == "__main__":
    main()
