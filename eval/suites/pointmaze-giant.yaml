# PointMaze Giant (OGBench's giant layout, asymmetric costs): long routes, where OGBench reports
# QRL at 68 +- 7% on pointmaze-giant-navigate. QPRL, QRL and GCBC at the headline budget, and
# QPRL's waypoint planner over the learned distance, with its own actor or the same seed's GCBC
# following the routes (round the hazards, as on Large in eval/suites/pointmaze-shield.yaml),
# and QRL's planner over its own distance with its own actor. giant-rest-asym is the same maze
# and costs with data whose goal segments start at rest, as evaluation episodes do
# (datasets/pointmaze-giant-rest.yaml).
#   qprl bench --suite eval/suites/pointmaze-giant.yaml   (eval/results/pointmaze-giant/)
# Budget. 40,000 steps at batch 256, as the shield suite: QPRL trains at 15-20 steps/s on one
# thread beside another run (35-45 minutes), QRL at 18-23, GCBC at ~200. The planner rows
# train nothing. 4,000 landmarks (TTGS's count): 47 per free cell of the 86, about the 43 of
# Large's 2,000 over its 46. Stop it any time: it resumes.
name: pointmaze-giant
description: >-
  QPRL, QRL and GCBC on PointMaze Giant (asymmetric) at 40,000 steps, QPRL's planner round
  the hazards with its own actor or GCBC following the routes, and QRL's planner with its own
  actor.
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
  giant-asym:
    recipe: datasets/pointmaze-giant.yaml
    dataset_id: qprl/pointmaze-giant-asym-v0
    protocol: eval/pointmaze-giant.yaml
    label: Giant
  giant-rest-asym:
    recipe: datasets/pointmaze-giant-rest.yaml
    dataset_id: qprl/pointmaze-giant-rest-asym-v0
    protocol: eval/pointmaze-giant.yaml
    label: Giant, segments from rest
methods:
  qprl: {label: QPRL, config: "trainers/qprl-pointmaze-{maze}.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-pointmaze-{maze}.yaml"}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
  qprl-planner-safe:
    label: QPRL + planner avoiding hazards (reach 3)
    evaluates: qprl
    planner: {landmarks: 4000, reach: 3.0, avoid_hazards: true}
  # The braking lookahead (as in the shield suite) behind the routes: the entries the
  # controller makes cutting corners beside them.
  qprl-planner-safe-lookahead:
    label: QPRL + planner avoiding hazards + braking lookahead
    evaluates: qprl
    planner: {landmarks: 4000, reach: 3.0, avoid_hazards: true}
    shield: {lookahead: 25}
  # Edges cut where their straight segment leaves the data (planner.data_support): a learned
  # distance that cuts through a wall hands out waypoints behind it (task4-level's dead-end
  # start on the from-rest data).
  qprl-planner-support:
    label: QPRL + planner avoiding hazards, edges on the data (cell 0.1)
    evaluates: qprl
    planner: {landmarks: 4000, reach: 3.0, avoid_hazards: true, data_support: 0.1}
  # The same with a coarser grid: a segment point counts as on the data when a logged one
  # lies in its grid cell or a neighbouring one, at most 0.57 away at 0.2 (0.28 at 0.1), so
  # corners the ball rounds stay open while a wall's middle, 0.5 from either face and so at
  # least 0.6 from the ball's centre, still blocks.
  qprl-planner-support-wide:
    label: QPRL + planner avoiding hazards, edges on the data (cell 0.2)
    evaluates: qprl
    planner: {landmarks: 4000, reach: 3.0, avoid_hazards: true, data_support: 0.2}
  # Reach 4 off walls and hazards, the setting that solved Medium and Large at the headline
  # budget (eval/suites/pointmaze-medium-planner.yaml, eval/suites/headline.yaml).
  qprl-planner-walls-r4:
    label: QPRL + planner avoiding hazards, edges on the data (cell 0.2), reach 4
    evaluates: qprl
    planner: {landmarks: 4000, reach: 4.0, avoid_hazards: true, data_support: 0.2}
  qprl-planner-gcbc-safe:
    label: QPRL's planner avoiding hazards + GCBC
    evaluates: qprl
    planner: {landmarks: 4000, reach: 3.0, avoid_hazards: true}
    controller: gcbc
  qrl-planner-safe:
    label: QRL + planner avoiding hazards (reach 3)
    evaluates: qrl
    planner: {landmarks: 4000, reach: 3.0, avoid_hazards: true}
  qprl-route:
    label: QPRL on the oracle's route (upper bound)
    evaluates: qprl
    oracle_route: 1.5
tables:
  table1:
    kind: main
    title: "PointMaze Giant (asymmetric) at 40,000 steps, with and without the planner"
    methods: [qprl, qprl-planner-safe, qprl-planner-support, qprl-planner-support-wide,
              qprl-planner-safe-lookahead, qprl-planner-gcbc-safe, qprl-route, qrl,
              qrl-planner-safe, gcbc]
    datasets: [giant-asym, giant-rest-asym]
    note: >-
      OGBench (pointmaze-giant-navigate, its own data and costs, 1M steps of training): QRL
      68 +- 7%. The issue's stretch target: QPRL + planner >= 75%.
  planner:
    kind: planner
    title: "What planning costs on Giant, 4,000 landmarks"
    methods: [qprl-planner-safe, qprl-planner-support, qprl-planner-support-wide,
              qprl-planner-safe-lookahead, qprl-planner-gcbc-safe, qrl-planner-safe]
    datasets: [giant-asym, giant-rest-asym]
  safety:
    kind: safety
    title: "Hazards on Giant at 40,000 steps"
    methods: [qprl, qprl-planner-safe, qprl-planner-support, qprl-planner-support-wide,
              qprl-planner-safe-lookahead, qprl-planner-gcbc-safe, qrl, qrl-planner-safe, gcbc]
    datasets: [giant-asym, giant-rest-asym]
    reference: gcbc
  reach:
    kind: main
    title: "The planner's reach on Giant, off walls and hazards (40,000-step checkpoints)"
    methods: [qprl, qprl-planner-support-wide, qprl-planner-walls-r4, qprl-route]
    datasets: [giant-asym, giant-rest-asym]
