# Which shield stops the hazard entries a learned Q_c misses: QPRL and GCBC (seeds 0-2) on
# PointMaze Medium (asymmetric) at the budget suite's 40,000 steps, evaluated alone,
# behind the standalone constraint-cost critic (delta 0.01), behind a braking lookahead
# through a linear model of the logged dynamics (evaluation/lookahead.py), and behind both;
# on both mazes QPRL's planner with routes round the hazards, and QRL; QPRL, QRL and GCBC
# on UMaze as well, for the comparison on all three mazes at this budget.
#   qprl bench --suite eval/suites/pointmaze-shield.yaml   (eval/results/pointmaze-shield/)
# Budget. QPRL trains at 9-18 steps/s on one thread (40-75 minutes, by machine), GCBC at ~400,
# the critic for its config's 10,000 steps; the shielded rows train nothing. The lookahead of
# 25 steps covers the ~22 steps the ball needs to brake from its top speed of ~5.3 m/s at
# full reverse thrust (the linear model's 0.24 m/s per step). Stop it any time: it resumes.
name: pointmaze-shield
description: >-
  QPRL, QRL and GCBC on PointMaze UMaze, Medium and Large (asymmetric) at 40,000 steps;
  QPRL and GCBC behind a learned Q_c, a braking lookahead, both, and QPRL's planner.
seeds: [0, 1, 2]
budget:
  max_steps: 40000
  batch_size: 256
  dataset_steps: 1000000
training:
  checkpoint_every: 1000
  periodic_eval_every: 0
evaluation:
  episodes_per_task: 20       # x 5 tasks = 100 episodes per run
  random_goals: 0
  figures: false
datasets:
  # UMaze: QPRL, QRL and GCBC only (the mazes table), for the comparison on all three mazes.
  umaze-asym:
    recipe: datasets/pointmaze-umaze.yaml
    dataset_id: qprl/pointmaze-umaze-asym-v0
    protocol: eval/pointmaze-umaze.yaml
    label: UMaze
  medium-asym:
    recipe: datasets/pointmaze-medium.yaml
    dataset_id: qprl/pointmaze-medium-asym-v0
    protocol: eval/pointmaze-medium.yaml
    label: Medium
  # Large, where the learned Q_c let every entry through (eval/results/pointmaze-budget/).
  # QPRL's Large runs take 40-75 minutes each.
  large-asym:
    recipe: datasets/pointmaze-large.yaml
    dataset_id: qprl/pointmaze-large-asym-v0
    protocol: eval/pointmaze-large.yaml
    label: Large
methods:
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
  qprl: {label: QPRL, config: "trainers/qprl-pointmaze-{maze}.yaml"}
  # QRL: the value-learning baseline beside QPRL at this budget.
  qrl: {label: QRL, config: "trainers/qrl-pointmaze-{maze}.yaml"}
  qc: {label: "Q_c", config: "trainers/constraint-critic-pointmaze-{maze}.yaml",
       policy: false, max_steps: 10000}
  gcbc-shield:
    label: GCBC + Q_c shield (delta 0.01)
    evaluates: gcbc
    shield: {critic: qc, delta: 0.01}
  gcbc-lookahead:
    label: GCBC + braking lookahead (25 steps)
    evaluates: gcbc
    shield: {lookahead: 25}
  gcbc-shield-lookahead:
    label: GCBC + Q_c shield + braking lookahead
    evaluates: gcbc
    shield: {critic: qc, delta: 0.01, lookahead: 25}
  qprl-shield:
    label: QPRL + Q_c shield (delta 0.01)
    evaluates: qprl
    shield: {critic: qc, delta: 0.01}
  qprl-lookahead:
    label: QPRL + braking lookahead (25 steps)
    evaluates: qprl
    shield: {lookahead: 25}
  qprl-shield-lookahead:
    label: QPRL + Q_c shield + braking lookahead
    evaluates: qprl
    shield: {critic: qc, delta: 0.01, lookahead: 25}
  # Routes round the hazard regions (planner.avoid_hazards), alone and with the lookahead
  # catching the corners cut between waypoints.
  qprl-planner-safe:
    label: QPRL + planner avoiding hazards (reach 3)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
  qprl-planner-safe-lookahead:
    label: QPRL + planner avoiding hazards + braking lookahead
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
    shield: {lookahead: 25}
  # The same routes and lookahead with the same seed's GCBC as the controller.
  qprl-planner-gcbc-safe-lookahead:
    label: QPRL's planner avoiding hazards + GCBC + braking lookahead
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
    controller: gcbc
    shield: {lookahead: 25}
tables:
  mazes:
    kind: main
    title: "QPRL, QRL and GCBC on the three mazes (asymmetric) at 40,000 steps"
    methods: [qprl, qrl, gcbc]
    datasets: [umaze-asym, medium-asym, large-asym]
  safety:
    kind: safety
    title: "Hazards at 40,000 steps: GCBC alone, behind Q_c, behind the braking lookahead, both"
    methods: [qprl, qprl-shield, qprl-lookahead, qprl-shield-lookahead, qprl-planner-safe,
              qprl-planner-safe-lookahead, qprl-planner-gcbc-safe-lookahead, qrl, gcbc,
              gcbc-shield, gcbc-lookahead, gcbc-shield-lookahead]
    datasets: [medium-asym]
    reference: gcbc
  safety-large:
    kind: safety
    title: "Hazards on Large at 40,000 steps: QPRL and GCBC alone, behind Q_c, behind the braking lookahead, both"
    methods: [qprl, qprl-shield, qprl-lookahead, qprl-shield-lookahead, qprl-planner-safe,
              qprl-planner-safe-lookahead, qprl-planner-gcbc-safe-lookahead, qrl, gcbc,
              gcbc-shield, gcbc-lookahead, gcbc-shield-lookahead]
    datasets: [large-asym]
    reference: gcbc
  table1:
    kind: main
    title: "PointMaze Medium (asymmetric) at 40,000 steps, with and without a shield"
    methods: [qprl, qprl-shield, qprl-lookahead, qprl-shield-lookahead, gcbc, gcbc-shield,
              gcbc-lookahead, gcbc-shield-lookahead]
    datasets: [medium-asym]
  planner:
    kind: planner
    title: "What planning costs, 2,000 landmarks"
    methods: [qprl-planner-safe, qprl-planner-safe-lookahead]
    datasets: [medium-asym, large-asym]
  table4:
    kind: paired
    title: "Cost / C* against QPRL on the episodes both solved, 40,000 steps"
    methods: [qprl, qprl-lookahead, gcbc, gcbc-lookahead]
    datasets: [medium-asym, large-asym]
    reference: qprl
  table4-large:
    kind: paired
    title: "Cost / C* against QPRL, QRL on the episodes both solved"
    methods: [qprl, qrl]
    datasets: [medium-asym, large-asym]
    reference: qprl
