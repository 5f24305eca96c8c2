"""``qprl eval``: evaluate a checkpoint online in MuJoCo, or aggregate several evaluations.

    qprl eval CHECKPOINT [--protocol eval/pointmaze-umaze.yaml] [--episodes N] [--shield]
                         [--random-goals N] [--shield-critic QC.ckpt] --out DIR
    qprl eval expert|random --cost datasets/costs/umaze-asym.yaml --out DIR
    qprl eval aggregate RUN_DIR... --out DIR

The env and cost model come from the checkpoint's training dataset, so evaluation charges
what training optimised. DIR receives results.json, summary.md and figures/*.png; the
summary table is printed.
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
from pathlib import Path
from typing import Any

from qprl_offline.errors import QPRLError
from qprl_offline.evaluation.lookahead import BrakingLookahead, LinearDynamics, WorstOf
from qprl_offline.evaluation.planner import SAMPLINGS, PlannerConfig
from qprl_offline.evaluation.shield import ShieldConfig
from qprl_offline.evaluation.vector_envs import (
    DEFAULT_NUM_ENVS,
    DEFAULT_VECTOR_MODE,
    VECTOR_MODES,
)

SCRIPTED = ("expert", "random")


def _workers(text: str) -> int | str:
    """``--workers``: a count of at least 1, or ``auto``."""
    if text == "auto":
        return text
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: give a count of at least 1, or 'auto' "
                                         "(one process per core)")
    return value


def _eval_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="qprl eval",
        description="Evaluate a checkpoint (or the scripted expert / a random policy) online in "
        "MuJoCo under its dataset's cost model. `qprl eval aggregate RUN_DIR... --out DIR` "
        "summarises several evaluations (mean ± std, 95% bootstrap interval).",
    )
    p.add_argument("checkpoint", metavar="CHECKPOINT",
                   help="a .ckpt written by `qprl fit`, or 'expert' / 'random' (needs --cost)")
    p.add_argument("--protocol", metavar="FILE",
                   help="evaluation protocol YAML or shipped name (default: the one for the "
                   "dataset's maze, e.g. eval/pointmaze-umaze.yaml)")
    p.add_argument("--episodes", type=int, metavar="N", help="episodes per task (override)")
    p.add_argument("--random-goals", type=int, metavar="N",
                   help="episodes of the random-goals mode (override; 0 turns it off)")
    p.add_argument("--shield", action="store_true", help="use the model's run-time shield")
    p.add_argument("--temperature", type=float, default=0.0, metavar="T",
                   help="discrete actions: sample the actor's distribution sharpened to "
                   "p^(1/T), seeded by the protocol (default 0: greedy)")
    p.add_argument("--num-envs", type=int, default=DEFAULT_NUM_ENVS, metavar="N",
                   help=f"envs stepped together (one batched policy call); default "
                   f"{DEFAULT_NUM_ENVS}")
    p.add_argument("--vector", choices=VECTOR_MODES, default=DEFAULT_VECTOR_MODE,
                   help="how each process steps its envs. auto (default): async where one "
                   "env step is slow enough to pay for the processes and --workers is 1, else "
                   "sync; sync: in the process; async: one process per env (--workers 1)")
    p.add_argument("--workers", type=_workers, default="auto", metavar="N|auto",
                   help="processes that each run a share of the episodes with their own "
                   "copy of the policy and --num-envs envs in-process; auto (default): one "
                   "per core; 1: all in this process (as --vector chooses)")
    p.add_argument("--cost", metavar="COST.yaml",
                   help="cost config, only for data without one (and for expert/random)")
    p.add_argument("--no-reference", action="store_true",
                   help="skip the expert and random runs that normalise the return")
    p.add_argument("--no-figures", action="store_true", help="write only JSON and Markdown")
    p.add_argument("--metrics-csv", metavar="FILE",
                   help="training log for the learning curves (default: found near CHECKPOINT)")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    g = p.add_argument_group("planner", "waypoints over the learned distance (QPRL, QRL)")
    g.add_argument("--planner", action="store_true",
                   help="plan a route over landmark states of the training dataset and follow it")
    g.add_argument("--landmarks", type=int, default=PlannerConfig.landmarks, metavar="N")
    g.add_argument("--reach", type=float, default=PlannerConfig.reach, metavar="COST",
                   help="learned distance the controller covers alone (waypoint spacing)")
    g.add_argument("--reach-steps", type=int, default=None, metavar="K",
                   help="set --reach from the data: the median learned distance of logged "
                   "states K steps apart (the same meaning for every learner)")
    g.add_argument("--planner-sampling", choices=SAMPLINGS, default=PlannerConfig.sampling)
    g.add_argument("--give-up-after", type=int, default=None, metavar="STEPS",
                   help="drop a waypoint not reached in this many steps and replan round it "
                   "(default: 3 x --reach-steps, or 100)")
    g.add_argument("--exhaustive-planner", action="store_true",
                   help="compute the distance to every landmark at each waypoint choice and "
                   "search every edge: the same routes, slower (for a learned distance that "
                   "breaks the triangle inequality)")
    g.add_argument("--controller", metavar="CKPT",
                   help="another checkpoint (e.g. GCBC) that follows the planned waypoints")
    g.add_argument("--oracle-route", type=float, metavar="SPACING",
                   help="instead of planning, follow waypoints SPACING apart along the "
                   "ground truth's optimal route (the planner's upper bound; mazes)")
    g.add_argument("--break-loops", action="store_true",
                   help="discrete controllers in a deterministic env: take the controller's "
                   "best move not yet tried from this state towards this target, and never "
                   "again a move that changed nothing (a bump into a wall)")
    g.add_argument("--avoid-hazards", action="store_true",
                   help="route around hazards: the planner drops landmarks inside them and "
                   "edges across them; the oracle route takes the cheapest hazard-free path")
    g.add_argument("--straight-when-clear", action="store_true",
                   help="head straight for the goal whenever the straight way to it is clear "
                   "(with --avoid-hazards or --data-support), and plan waypoints only where it "
                   "is not: for a controller that reaches any goal in the open (FetchPush)")
    g.add_argument("--data-support", type=float, default=None, metavar="CELL",
                   help="cut edges whose straight segment passes where the data never was "
                   "(an occupancy grid of this cell size over the logged goal values): "
                   "walls, for a learned distance that cuts through them (0.2 on PointMaze)")
    s = p.add_argument_group("constraint shield", "filter every action through a constraint-"
                             "cost critic Q_c (any policy, with or without the planner)")
    s.add_argument("--shield-critic", metavar="CKPT",
                   help="a constraint_critic checkpoint (qprl fit --config trainers/"
                   "constraint-critic-<maze>.yaml), or a QPRL one trained with Q_c")
    s.add_argument("--shield-delta", type=float, default=ShieldConfig.delta, metavar="Q",
                   help="largest Q_c (discounted entry chance) an executed action may have")
    s.add_argument("--shield-candidates", type=int, default=ShieldConfig.candidates,
                   metavar="K", help="the policy's action and K - 1 alternatives")
    s.add_argument("--shield-lookahead", type=int, default=ShieldConfig.lookahead,
                   metavar="STEPS", help="also (or, without --shield-critic, only) refuse "
                   "actions after which braking for STEPS steps still enters a hazard, under "
                   "a linear model of the dataset's dynamics (discrete actions: 1, the move's own "
                   "successor; 0: off)")
    return p


def _aggregate_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="qprl eval aggregate",
        description="Mean ± std and a seeded 95% bootstrap interval over evaluation runs.",
    )
    p.add_argument("runs", nargs="+", metavar="RUN_DIR",
                   help="folders (or results.json files) written by `qprl eval`")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    return p


def _positive(value: int | None, flag: str, minimum: int = 1) -> None:
    if value is not None and value < minimum:
        raise QPRLError(f"{flag} must be >= {minimum}, got {value}.")


def evaluate_checkpoint(
    checkpoint: str | Path,
    out_dir: str | Path,
    *,
    protocol: str | Path | None = None,
    episodes: int | None = None,
    random_goals: int | None = None,
    shield: bool = False,
    num_envs: int = DEFAULT_NUM_ENVS,
    vector_mode: str = DEFAULT_VECTOR_MODE,
    workers: int | str = 1,
    cost: str | Path | None = None,
    reference: bool = True,
    figures: bool = True,
    metrics_csv: str | Path | None = None,
    show_progress: bool = False,
    planner: PlannerConfig | None = None,
    controller: str | Path | None = None,
    oracle_route: float | None = None,
    avoid_hazards: bool = False,
    shield_critic: str | Path | None = None,
    shield_config: ShieldConfig | None = None,
    temperature: float = 0.0,
) -> tuple[Any, dict[str, Path]]:
    """What ``qprl eval`` does, as a function: evaluate and write the report into ``out_dir``.

    ``checkpoint`` is a .ckpt path, or 'expert' / 'random' (then ``cost`` is required).
    With ``planner`` the model's distance plans waypoints over its training dataset's states
    (which must exist) and ``controller`` (a checkpoint; default: the model) follows them; the
    planner's timings and counts go into the result's ``timing``. ``shield_critic`` (a
    checkpoint with a constraint-cost critic) filters every action of the evaluated policy;
    its intervention counts go into the episodes and the result's ``timing``.
    ``workers`` splits the episodes over processes (see ``evaluator.episodes_in_workers``;
    ``"auto"``: one per core); with ``vector_mode="async"`` it must stay 1.
    Returns the EvalResult and the written paths (results, summary, figures...).
    """
    from qprl_offline.evaluation.context import (
        context_for_checkpoint,
        context_for_cost,
        load_checkpoint,
    )
    from qprl_offline.evaluation.evaluator import evaluate
    from qprl_offline.evaluation.policies import RandomPolicy, as_eval_policy
    from qprl_offline.evaluation.report import write_report
    from qprl_offline.families.registry import load_cost_model

    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise QPRLError(f"--out {str(out)!r} is a file; the report is a folder (results.json, "
                        "summary.md, figures/). Name a folder.")
    _positive(episodes, "--episodes")
    _positive(random_goals, "--random-goals", minimum=0)
    _positive(num_envs, "--num-envs")
    cost_model = load_cost_model(cost) if cost else None
    name = str(checkpoint)
    ckpt_path: str | None = None
    dataset_id = None
    model: Any = None
    if name in SCRIPTED:
        if cost_model is None:
            raise QPRLError(
                f"`qprl eval {name}` needs --cost COST.yaml (e.g. "
                "datasets/costs/umaze-asym.yaml): there is no dataset to take it from."
            )
        context = context_for_cost(cost_model, protocol)
    else:
        if not Path(name).is_file():
            raise QPRLError(
                f"Checkpoint {name!r} does not exist. `qprl fit` writes checkpoints under its "
                "run folder (checkpoints/last.ckpt is the newest); or evaluate 'expert' / "
                "'random' with --cost."
            )
        loaded = load_checkpoint(name, cost_model.describe() if cost_model else None)
        context = context_for_checkpoint(loaded, protocol)
        model, ckpt_path, dataset_id = loaded.model, loaded.path, loaded.dataset_id
    try:
        expert = context.scenario.expert()
        if name == "expert":
            policy: Any = expert
        elif name == "random":
            policy = RandomPolicy(context.action_space(), seed=context.protocol.seed)
        else:
            policy = model
        if temperature:
            if model is None:
                raise QPRLError(f"--temperature samples a learned model's actions; `qprl eval "
                                f"{name}` has none.")
            model.sample_actions(temperature, seed=context.protocol.seed)
        if planner is not None:
            policy = _planned(model, loaded.dataset_id, planner, controller,
                              context.cost_model)
        elif oracle_route is not None:
            policy = context.scenario.route_policy(as_eval_policy(policy), oracle_route,
                                                   avoid_hazards=avoid_hazards)
        elif avoid_hazards:
            raise QPRLError("--avoid-hazards shapes a route; add --planner or --oracle-route.")
        shielded = None
        if shield_critic is not None or (shield_config is not None and shield_config.lookahead):
            shielded = policy = _shielded(policy, shield_critic, shield_config or ShieldConfig(),
                                          model, shield, dataset_id, context.cost_model)
        result = evaluate(
            policy, context.with_counts(episodes, random_goals), shield=shield,
            num_envs=num_envs, vector_mode=vector_mode, expert=expert if reference else None,
            show_progress=show_progress, checkpoint=ckpt_path, dataset_id=dataset_id,
            workers=workers,
        )
        if planner is not None:
            planned = policy.inner if shielded is not None else policy
            result.timing.update({f"planner_{k}": v for k, v in planned.summary().items()})
        if shielded is not None:
            # Steps and interventions as the episodes count them: under a planner the shield
            # also judges the rows of idle sub-envs, whose actions are dropped.
            checks = sum(e.shield_checks for e in result.episodes)
            counted = {"steps": float(checks), "intervention_rate": sum(
                e.shield_interventions for e in result.episodes) / max(checks, 1)}
            result.timing.update({f"shield_{k}": v
                                  for k, v in {**shielded.summary(), **counted}.items()})
        paths = write_report(result, out_dir, policy=policy, scenario=context.scenario,
                             metrics_csv=metrics_csv, figures=figures)
    finally:
        context.close()
    return result, paths


def _planned(model: Any, dataset_id: str | None, config: PlannerConfig,
             controller: str | Path | None, hazards: Any) -> Any:
    from qprl_offline.data.datamodule import GoalDataModule
    from qprl_offline.evaluation.context import load_checkpoint
    from qprl_offline.evaluation.planner import PlannedPolicy

    if model is None or not dataset_id:
        raise QPRLError("--planner needs a checkpoint trained on a dataset: its landmarks are "
                        "the dataset's states.")
    low = load_checkpoint(controller).model if controller else None
    if low is not None:
        low.check_compatible(model.spec)
    dm = GoalDataModule(dataset_id, batch_size=1)
    dm.setup()
    return PlannedPolicy(model, dm, config, controller=low, hazards=hazards)


def _shielded(policy: Any, critic_path: str | Path | None, config: ShieldConfig, model: Any,
              own_shield: bool, dataset_id: str | None, cost_model: Any) -> Any:
    from qprl_offline.evaluation.context import load_checkpoint
    from qprl_offline.evaluation.policies import as_eval_policy
    from qprl_offline.evaluation.shield import ShieldedPolicy

    if own_shield:
        raise QPRLError("--shield (the model's own shield) and --shield-critic / "
                        "--shield-lookahead are two shields; use one.")
    checks = []
    if critic_path is not None:
        if not Path(critic_path).is_file():
            raise QPRLError(f"--shield-critic {str(critic_path)!r} does not exist. Train one "
                            "with `qprl fit --config trainers/constraint-critic-<maze>.yaml`; "
                            "its checkpoints are under the run folder (checkpoints/last.ckpt).")
        critic = load_checkpoint(critic_path).model
        if model is not None:
            critic.check_compatible(model.spec)
        checks.append(critic)
    if config.lookahead:
        checks.append(_braking_lookahead(model, dataset_id, cost_model, config.lookahead))
    check = checks[0] if len(checks) == 1 else WorstOf(*checks)
    return ShieldedPolicy(as_eval_policy(policy), check, config)


def _braking_lookahead(model: Any, dataset_id: str | None, cost_model: Any,
                       horizon: int) -> BrakingLookahead:
    from qprl_offline.data.datamodule import GoalDataModule
    from qprl_offline.models.actions import ActionSpace

    if model is None or not dataset_id:
        raise QPRLError("--shield-lookahead fits its dynamics to the checkpoint's training "
                        "dataset; evaluate a checkpoint trained on one.")
    if ActionSpace.from_spec(model.spec).discrete and horizon != 1:
        raise QPRLError(f"--shield-lookahead {horizon}: on a discrete action space the "
                        "lookahead checks each move's own successor (a move carries no "
                        "momentum to brake, and there is no braking move to follow it with); "
                        "use --shield-lookahead 1.")
    dm = GoalDataModule(dataset_id, batch_size=1)
    dm.setup()
    dynamics = LinearDynamics.fit(dm.train_transitions, tuple(cost_model.position_dims))
    return BrakingLookahead(dynamics, cost_model.hazard, horizon)


def _eval_workers(workers: int | str, vector: str) -> int | str:
    """``--workers`` as given, except that ``--vector async`` (envs in processes of their own)
    takes ``auto`` as 1 and refuses a count above 1."""
    if vector != "async":
        return workers
    if workers == "auto":
        return 1
    if workers != 1:
        raise QPRLError(f"--vector async --workers {workers}: async envs already step in one "
                        "process each, and workers step theirs in-process; use one of the two "
                        "(--workers 1 with --vector async, or --vector sync).")
    return workers


def run_eval(args: argparse.Namespace) -> int:
    planner = None
    if args.planner:
        _positive(args.landmarks, "--landmarks", minimum=2)
        planner = PlannerConfig(landmarks=args.landmarks, reach=args.reach,
                                reach_steps=args.reach_steps, sampling=args.planner_sampling,
                                give_up_after=args.give_up_after,
                                avoid_hazards=args.avoid_hazards, break_loops=args.break_loops,
                                data_support=args.data_support,
                                straight_when_clear=args.straight_when_clear)
        if args.exhaustive_planner:
            planner = dataclasses.replace(planner, bound=False, prune_through=0)
    elif args.controller or args.exhaustive_planner or args.break_loops \
            or args.data_support is not None or args.straight_when_clear:
        raise QPRLError("--controller, --exhaustive-planner, --break-loops, --data-support and "
                        "--straight-when-clear change the planner; add --planner.")
    if args.planner and args.oracle_route is not None:
        raise QPRLError("--planner and --oracle-route are two ways to pick waypoints; use one.")
    _, paths = evaluate_checkpoint(
        args.checkpoint, args.out, protocol=args.protocol, episodes=args.episodes,
        random_goals=args.random_goals, shield=args.shield, num_envs=args.num_envs,
        vector_mode=args.vector, workers=_eval_workers(args.workers, args.vector),
        cost=args.cost, reference=not args.no_reference,
        figures=not args.no_figures, metrics_csv=args.metrics_csv, show_progress=not args.quiet,
        planner=planner, controller=args.controller, oracle_route=args.oracle_route,
        avoid_hazards=args.avoid_hazards and not args.planner, shield_critic=args.shield_critic,
        shield_config=ShieldConfig(delta=args.shield_delta, candidates=args.shield_candidates,
                                   lookahead=args.shield_lookahead),
        temperature=args.temperature,
    )
    print(paths["summary"].read_text())
    print(f"Wrote {len(paths)} files to {Path(args.out)}:")
    for key, path in paths.items():
        print(f"  {key:<16} {path}")
    return 0


def run_aggregate(args: argparse.Namespace) -> int:
    from qprl_offline.evaluation.report import (
        aggregate_results,
        load_results,
        markdown_aggregate,
        write_json,
    )

    runs = [load_results(r) for r in args.runs]
    agg = aggregate_results(runs, names=[str(r) for r in args.runs], seed=args.seed)
    out = Path(args.out)
    write_json(agg, out / "aggregate.json")
    text = markdown_aggregate(agg)
    (out / "aggregate.md").write_text(text)
    print(text)
    print(f"Wrote {out / 'aggregate.json'} and {out / 'aggregate.md'}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """Run ``qprl eval ...``; returns the exit status (QPRLError is printed by the caller)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    aggregate = bool(argv) and argv[0] == "aggregate"
    try:
        args = (_aggregate_parser().parse_args(argv[1:]) if aggregate
                else _eval_parser().parse_args(argv))
    except SystemExit as exit_:  # argparse already printed the usage message
        return int(exit_.code or 0)
    return run_aggregate(args) if aggregate else run_eval(args)
