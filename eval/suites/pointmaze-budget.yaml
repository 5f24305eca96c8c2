# What the step budget does: QPRL, QRL and GCBC on PointMaze Medium and Large (asymmetric
# costs) trained for 40,000 gradient steps instead of the headline's 10,000, evaluated every
# 10,000 steps on the protocol's tasks (20 episodes per task each time, the eval/success
# learning curves), then 20 episodes per task at the end.
#   qprl bench --suite eval/suites/pointmaze-budget.yaml   (eval/results/pointmaze-budget/)
# Budget. 40,000 steps is what fits the 30 CPU-minutes a run may take: QPRL trains at 26-29
# steps/s two-up on one thread here (~25 minutes), QRL at 34-36 (~20), GCBC at ~420 (~2).
# Every other setting is the shipped trainer config's. QPRL gets 2 seeds and QRL 1 (each
# 40,000-step run costs 20-30 CPU-minutes), GCBC 3. The shielded rows filter the same
# checkpoints through a standalone constraint-cost critic (qc, policy: false) and train
# nothing themselves. Stop it any time: it resumes.
name: pointmaze-budget
description: >-
  QPRL, QRL and GCBC on PointMaze Medium and Large (asymmetric) at 40,000 gradient steps,
  with periodic evaluations every 10,000 steps.
seeds: [0, 1, 2]
budget:
  max_steps: 40000
  batch_size: 256
  dataset_steps: 1000000
training:
  checkpoint_every: 1000
  periodic_eval_every: 10000
  periodic_eval_episodes: 20  # x 5 tasks = 100 episodes per point
evaluation:
  episodes_per_task: 20       # x 5 tasks = 100 episodes per run
  random_goals: 0
  figures: false
datasets:
  medium-asym:
    recipe: datasets/pointmaze-medium.yaml
    dataset_id: qprl/pointmaze-medium-asym-v0
    protocol: eval/pointmaze-medium.yaml
    label: Medium
  large-asym:
    recipe: datasets/pointmaze-large.yaml
    dataset_id: qprl/pointmaze-large-asym-v0
    protocol: eval/pointmaze-large.yaml
    label: Large
methods:
  qprl: {label: QPRL, config: "trainers/qprl-pointmaze-{maze}.yaml", seeds: [0, 1]}
  qrl: {label: QRL, config: "trainers/qrl-pointmaze-{maze}.yaml", seeds: [0]}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
  qprl-planner:
    label: QPRL + planner (reach 3)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0}
  # Routes that go round the hazard regions (the safety suite's planner rows, at 40,000 steps).
  qprl-planner-safe:
    label: QPRL + planner avoiding hazards (reach 3)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
  # The same routes followed by the same seed's GCBC, which at this budget is the stronger
  # flat policy on Large.
  qprl-planner-gcbc:
    label: QPRL's planner + GCBC (reach 3)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0}
    controller: gcbc
  # A standalone constraint-cost critic Q_c (learners/constraint_critic.py) on the same data;
  # it acts as no policy, and shields the rows below. It trains for its shipped config's
  # 10,000 steps: on the 40,000-step QPRL Medium checkpoint (seed 0, 100 task episodes) a
  # 10,000-step critic at delta 0.05 / 0.02 / 0.01 let 0.12 / 0.04 / 0.01 hazard entries per
  # episode through (99 / 98 / 98% success), one trained for 40,000 steps 0.12 at 0.01 and
  # still 0.04 at 0.001 while replacing 7% of actions (trained longer, it tells entering
  # actions apart less well).
  qc: {label: "Q_c", config: "trainers/constraint-critic-pointmaze-{maze}.yaml",
       policy: false, max_steps: 10000, seeds: [0, 1]}
  qprl-shield:
    label: QPRL + shield (delta 0.01)
    evaluates: qprl
    shield: {critic: qc, delta: 0.01}
  qrl-shield:
    label: QRL + shield (delta 0.01)
    evaluates: qrl
    shield: {critic: qc, delta: 0.01}
  gcbc-shield:
    label: GCBC + shield (delta 0.01)
    evaluates: gcbc
    shield: {critic: qc, delta: 0.01}
    seeds: [0, 1]
  qprl-planner-safe-shield:
    label: QPRL + planner avoiding hazards + shield (delta 0.01)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
    shield: {critic: qc, delta: 0.01}
tables:
  table1:
    kind: main
    title: "PointMaze (asymmetric) at 40,000 gradient steps"
    methods: [qprl, qprl-shield, qrl, qrl-shield, gcbc, gcbc-shield, qprl-planner,
              qprl-planner-safe, qprl-planner-gcbc, qprl-planner-safe-shield]
    datasets: [medium-asym, large-asym]
  steps:
    kind: curve
    title: "Success during training, PointMaze (asymmetric), every 10,000 steps"
    methods: [qprl, qrl, gcbc]
    datasets: [medium-asym, large-asym]
  safety:
    kind: safety
    title: "Hazards at 40,000 steps: each policy alone and behind the Q_c shield (delta 0.01)"
    methods: [qprl, qprl-shield, qrl, qrl-shield, gcbc, gcbc-shield, qprl-planner-safe,
              qprl-planner-safe-shield]
    datasets: [medium-asym, large-asym]
    reference: qrl
  planner:
    kind: planner
    title: "What planning costs, PointMaze (asymmetric), 2,000 landmarks"
    methods: [qprl-planner, qprl-planner-safe, qprl-planner-gcbc]
    datasets: [medium-asym, large-asym]
