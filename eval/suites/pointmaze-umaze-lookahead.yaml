# What the braking lookahead does to the cost of paths on PointMaze UMaze (asymmetric), where
# QPRL, QRL and GCBC all reach their goals at 40,000 steps but pay cost / C* 1.39-1.42
# (eval/results/pointmaze-shield/mazes.md). UMaze's two hazard boxes cost 5.0 an entry:
# QPRL's seed 0 there entered 0.14 times an episode, 0.70 of its mean cost of 6.31 against
# C* 4.63. On Medium the lookahead took the same entries away at no loss of success (cost /
# C* 1.27 -> 1.19). QPRL's planner round the hazards (with the lookahead behind it) is the
# planner issue's UMaze row.
#   qprl bench --suite eval/suites/pointmaze-umaze-lookahead.yaml
#   (eval/results/pointmaze-umaze-lookahead/)
# Budget. 40,000 steps at batch 256, as the shield suite, whose UMaze runs trained at about 20
# steps/s (QPRL, 35 minutes) on one thread beside another run; GCBC at ~200. Seed 0 of QPRL and
# GCBC ran at 1526167 (QPRL 49 minutes, 15 steps/s, beside another run), seeds 1-2 at b28bb08,
# seeds 3-4 and QRL's seed 0 at e9c9655 (QPRL 34-35 minutes, QRL 29). The lookahead and
# planner rows train nothing. Stop it any time: it resumes.
name: pointmaze-umaze-lookahead
description: >-
  QPRL, QRL and GCBC on PointMaze UMaze (asymmetric) at 40,000 steps, alone and behind the
  braking lookahead, and QPRL's planner round the hazards.
seeds: [0, 1, 2, 3, 4]   # the planner issue asks for 5; QRL runs where time allows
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
  umaze-asym:
    recipe: datasets/pointmaze-umaze.yaml
    dataset_id: qprl/pointmaze-umaze-asym-v0
    protocol: eval/pointmaze-umaze.yaml
    label: UMaze
methods:
  qprl: {label: QPRL, config: "trainers/qprl-pointmaze-{maze}.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-pointmaze-{maze}.yaml"}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
  qprl-lookahead:
    label: QPRL + braking lookahead (25 steps)
    evaluates: qprl
    shield: {lookahead: 25}
  qrl-lookahead:
    label: QRL + braking lookahead (25 steps)
    evaluates: qrl
    shield: {lookahead: 25}
  gcbc-lookahead:
    label: GCBC + braking lookahead (25 steps)
    evaluates: gcbc
    shield: {lookahead: 25}
  qprl-planner-safe:
    label: QPRL + planner avoiding hazards (reach 3)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
  qprl-planner-safe-lookahead:
    label: QPRL + planner avoiding hazards + braking lookahead
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
    shield: {lookahead: 25}
tables:
  table1:
    kind: main
    title: "PointMaze UMaze (asymmetric) at 40,000 steps, alone and behind the braking lookahead"
    methods: [qprl, qprl-lookahead, qprl-planner-safe, qprl-planner-safe-lookahead, qrl,
              qrl-lookahead, gcbc, gcbc-lookahead]
    datasets: [umaze-asym]
    note: >-
      The value-learner issue's target: QPRL's cost / C* <= 1.2 on UMaze; the planner
      issue's: QPRL + planner >= 98% at cost / C* <= 1.3.
  safety:
    kind: safety
    title: "Hazards on UMaze at 40,000 steps"
    methods: [qprl, qprl-lookahead, qprl-planner-safe, qprl-planner-safe-lookahead, qrl,
              qrl-lookahead, gcbc, gcbc-lookahead]
    datasets: [umaze-asym]
    reference: gcbc
  table4:
    kind: paired
    title: "Cost / C* against QPRL on the episodes both solved"
    methods: [qprl, qprl-lookahead, qrl, gcbc]
    datasets: [umaze-asym]
    reference: qprl
