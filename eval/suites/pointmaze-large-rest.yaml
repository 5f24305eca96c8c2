# PointMaze Large (asymmetric) with data whose goal segments start at rest, as every
# evaluation episode does (datasets/pointmaze-large-rest.yaml). On Giant the same recipe
# option took QPRL + planner from 66 to 81% (eval/suites/pointmaze-giant.yaml). The D4RL-data
# reference is eval/suites/pointmaze-shield.yaml's Large: the same configs, budget, protocol,
# planner and hazard-aware routes, on datasets/pointmaze-large.yaml.
#   qprl bench --suite eval/suites/pointmaze-large-rest.yaml   (eval/results/pointmaze-large-rest/)
# Budget. 40,000 steps at batch 256, as the shield suite: QPRL trained at 14.8 steps/s on one
# thread beside another run (50 minutes), QRL at 22 (32 minutes), GCBC at ~200 (5 minutes).
# The planner and route rows train nothing. Stop it any time: it resumes.
name: pointmaze-large-rest
description: >-
  QPRL, QRL and GCBC on PointMaze Large (asymmetric) from data whose segments start at rest,
  at 40,000 steps; QPRL's planner round the hazards with its own actor or GCBC following the
  routes, QRL's planner, and QPRL on the oracle's route.
seeds: [0, 1, 2, 3, 4]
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
  large-rest-asym:
    recipe: datasets/pointmaze-large-rest.yaml
    dataset_id: qprl/pointmaze-large-rest-asym-v0
    protocol: eval/pointmaze-large.yaml
    label: Large, segments from rest
methods:
  qprl: {label: QPRL, config: "trainers/qprl-pointmaze-{maze}.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-pointmaze-{maze}.yaml", seeds: [0, 1, 2]}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
  qprl-planner-safe:
    label: QPRL + planner avoiding hazards (reach 3)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
  qprl-planner-support:
    label: QPRL + planner avoiding hazards, edges on the data (cell 0.1)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true, data_support: 0.1}
  # The same with a coarser grid: a segment point counts as on the data when a logged one
  # lies in its grid cell or a neighbouring one, at most 0.57 away at 0.2 (0.28 at 0.1), so
  # corners the ball rounds stay open while a wall's middle, 0.5 from either face and so at
  # least 0.6 from the ball's centre, still blocks.
  qprl-planner-support-wide:
    label: QPRL + planner avoiding hazards, edges on the data (cell 0.2)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true, data_support: 0.2}
  qprl-planner-gcbc-safe:
    label: QPRL's planner avoiding hazards + GCBC
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
    controller: gcbc
  qrl-planner-safe:
    label: QRL + planner avoiding hazards (reach 3)
    evaluates: qrl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
  qprl-route:
    label: QPRL on the oracle's route (upper bound)
    evaluates: qprl
    oracle_route: 1.5
tables:
  table1:
    kind: main
    title: "PointMaze Large (asymmetric), segments from rest, at 40,000 steps"
    methods: [qprl, qprl-planner-safe, qprl-planner-support, qprl-planner-support-wide,
              qprl-planner-gcbc-safe, qprl-route, qrl, qrl-planner-safe, gcbc]
    datasets: [large-rest-asym]
    note: >-
      On the D4RL data (eval/results/pointmaze-shield/, seeds 0-2): QPRL 73.7 +- 15.3%, QPRL +
      planner avoiding hazards 82.7 +- 6.5%, its routes with GCBC 95.3 +- 6.4%, QRL 82.7 +-
      7.6%, GCBC 70.3 +- 7.4%. The planner issue's target: QPRL + planner >= 85%.
  planner:
    kind: planner
    title: "What planning costs on Large, 2,000 landmarks"
    methods: [qprl-planner-safe, qprl-planner-support, qprl-planner-support-wide,
              qprl-planner-gcbc-safe, qrl-planner-safe]
    datasets: [large-rest-asym]
  safety:
    kind: safety
    title: "Hazards on Large, segments from rest, at 40,000 steps"
    methods: [qprl, qprl-planner-safe, qprl-planner-support, qprl-planner-support-wide,
              qprl-planner-gcbc-safe, qrl, qrl-planner-safe, gcbc]
    datasets: [large-rest-asym]
    reference: gcbc
  table4:
    kind: paired
    title: "Cost / C* against QPRL on the episodes both solved"
    methods: [qprl, qrl, gcbc]
    datasets: [large-rest-asym]
    reference: qprl
