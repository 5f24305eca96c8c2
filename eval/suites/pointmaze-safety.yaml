# Does the safety layer avoid hazards? Table 3 of the paper on PointMaze Medium and Large with
# asymmetric costs and hazards, at the headline budget (10,000 steps), 3 seeds, 250 task
# episodes per run (50 per protocol task):
#   qprl bench --suite eval/suites/pointmaze-safety.yaml   (eval/results/pointmaze-safety/)
# Policies: QPRL with the paper's Lyapunov layer on Phi, QPRL with the layer on the
# constraint-cost critic Q_c (trainers/qprl-qc-pointmaze-*.yaml), QRL and GCBC; each again
# behind the run-time shield, whose Q_c is the same seed's QPRL-Q_c checkpoint (delta 0.05), so
# "the policy avoids hazards" and "the shield stops it" are separate rows. Shielded rows train
# nothing. The scripted expert's rate is the reference the README quotes beside it. The
# planner table evaluates the same QPRL checkpoints with the waypoint planner (what it does to
# success and to hazard entries); shield_delta tries stricter thresholds (0.02, 0.01), and
# routing plans around hazards (planner.avoid_hazards), alone and behind the shield. Every row
# past the four trained methods trains nothing.
name: pointmaze-safety
description: >-
  Hazard entries per episode, episodes with an entry, shield interventions, success and
  cost / C* of QPRL (Phi and Q_c layers), QRL and GCBC, alone and shielded, on PointMaze
  Medium and Large with asymmetric costs and hazards.
seeds: [0, 1, 2]
budget:
  max_steps: 10000
  batch_size: 256
  dataset_steps: 1000000
training:
  checkpoint_every: 1000
  periodic_eval_every: 0
evaluation:
  episodes_per_task: 50      # x 5 tasks = 250 episodes per run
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
  qprl: {label: QPRL (Phi layer), config: "trainers/qprl-pointmaze-{maze}.yaml"}
  qprl-qc: {label: QPRL (Q_c layer), config: "trainers/qprl-qc-pointmaze-{maze}.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-pointmaze-{maze}.yaml"}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
  qprl-shield:
    label: QPRL (Phi layer) + shield
    evaluates: qprl
    shield: {critic: qprl-qc, delta: 0.05}
  qprl-qc-shield:
    label: QPRL (Q_c layer) + shield
    evaluates: qprl-qc
    shield: {critic: qprl-qc, delta: 0.05}
  qrl-shield:
    label: QRL + shield
    evaluates: qrl
    shield: {critic: qprl-qc, delta: 0.05}
  gcbc-shield:
    label: GCBC + shield
    evaluates: gcbc
    shield: {critic: qprl-qc, delta: 0.05}
  # The shield's threshold: delta 0.05 above, and two stricter ones (rows that train nothing).
  qprl-shield-d02:
    label: QPRL (Phi layer) + shield (delta 0.02)
    evaluates: qprl
    shield: {critic: qprl-qc, delta: 0.02}
  qprl-shield-d01:
    label: QPRL (Phi layer) + shield (delta 0.01)
    evaluates: qprl
    shield: {critic: qprl-qc, delta: 0.01}
  qrl-shield-d02:
    label: QRL + shield (delta 0.02)
    evaluates: qrl
    shield: {critic: qprl-qc, delta: 0.02}
  qrl-shield-d01:
    label: QRL + shield (delta 0.01)
    evaluates: qrl
    shield: {critic: qprl-qc, delta: 0.01}
  gcbc-shield-d02:
    label: GCBC + shield (delta 0.02)
    evaluates: gcbc
    shield: {critic: qprl-qc, delta: 0.02}
  gcbc-shield-d01:
    label: GCBC + shield (delta 0.01)
    evaluates: gcbc
    shield: {critic: qprl-qc, delta: 0.01}
  qprl-planner:
    label: QPRL (Phi layer) + planner (reach 3)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0}
  # Hazard-aware routing: landmarks inside hazards left out, edges that cross one cut.
  qprl-planner-safe:
    label: QPRL (Phi layer) + planner avoiding hazards
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
  qprl-planner-safe-shield:
    label: QPRL (Phi layer) + planner avoiding hazards + shield (delta 0.02)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
    shield: {critic: qprl-qc, delta: 0.02}
tables:
  table3:
    kind: safety
    title: "Hazards on PointMaze (asymmetric), 10,000 steps, 250 task episodes per seed"
    methods: [qprl, qprl-qc, qrl, gcbc, qprl-shield, qprl-qc-shield, qrl-shield, gcbc-shield]
    datasets: [medium-asym, large-asym]
    reference: qrl
  shield_delta:
    kind: safety
    title: "The shield's threshold delta (0.05, 0.02, 0.01), same checkpoints, 250 task episodes per seed"
    methods: [qprl, qprl-shield, qprl-shield-d02, qprl-shield-d01, qrl, qrl-shield, qrl-shield-d02,
              qrl-shield-d01, gcbc, gcbc-shield, gcbc-shield-d02, gcbc-shield-d01]
    datasets: [medium-asym, large-asym]
    reference: qrl
  routing:
    kind: safety
    title: "Routes around hazards: QPRL flat, with the planner, with hazard-aware routing, and shielded, 250 task episodes per seed"
    methods: [qprl, qprl-shield-d02, qprl-planner, qprl-planner-safe, qprl-planner-safe-shield, qrl]
    datasets: [medium-asym, large-asym]
    reference: qrl
  planner:
    kind: main
    title: "QPRL with and without the waypoint planner on PointMaze (asymmetric), 10,000 steps, 250 task episodes per seed"
    methods: [qprl, qprl-planner, qprl-planner-safe, qprl-planner-safe-shield, gcbc]
    datasets: [medium-asym, large-asym]
