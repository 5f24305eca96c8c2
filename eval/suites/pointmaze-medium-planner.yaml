# The waypoint planner on PointMaze Medium (asymmetric, the D4RL-recipe data) at 5 seeds and
# the headline suite's budget (eval/suites/headline.yaml: 10,000 steps at batch 256), for the
# planner targets on Medium: QPRL + planner >= 95% success at cost / C* <= 1.3.
#   qprl bench --suite eval/suites/pointmaze-medium-planner.yaml   (eval/results/pointmaze-medium-planner/)
# Budget. QPRL trains at 17-18 steps/s on one thread beside another run (about 10 minutes for
# 10,000 steps), QRL at ~22 (8 minutes), GCBC at ~280 (1.3 minutes). The planner and route
# rows train nothing.
name: pointmaze-medium-planner
description: >-
  QPRL, QRL and GCBC on PointMaze Medium (asymmetric) at 10,000 steps, 5 seeds; QPRL's planner
  (reach 3, 2,000 landmarks) plain and round the hazards, its hazard-aware routes with GCBC
  following, QPRL on the oracle's route, and the planner's reach from 2 to 5.
seeds: [0, 1, 2, 3, 4]
budget:
  max_steps: 10000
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
  medium-asym:
    recipe: datasets/pointmaze-medium.yaml
    dataset_id: qprl/pointmaze-medium-asym-v0
    protocol: eval/pointmaze-medium.yaml
    label: Medium
methods:
  qprl: {label: QPRL, config: "trainers/qprl-pointmaze-{maze}.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-pointmaze-{maze}.yaml"}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
  qprl-planner:
    label: QPRL + planner (reach 3)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0}
  qprl-planner-safe:
    label: QPRL + planner avoiding hazards (reach 3)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
  qprl-planner-gcbc-safe:
    label: QPRL's planner avoiding hazards + GCBC
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
    controller: gcbc
  # The braking lookahead behind the actor (qprl eval --shield-lookahead 25): an action after
  # which braking for 25 steps still enters a hazard, under a linear model of the logged
  # moves, is replaced; it also keeps the ball from overshooting waypoints into walls.
  qprl-lookahead:
    label: QPRL + braking lookahead (25 steps)
    evaluates: qprl
    shield: {lookahead: 25}
  qprl-planner-safe-lookahead:
    label: QPRL + planner avoiding hazards + braking lookahead
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
    shield: {lookahead: 25}
  # The reach round the hazards: how far the actor is trusted to go alone. Shorter hands out
  # waypoints more often, longer goes straight for the goal sooner.
  qprl-planner-safe-r2:
    label: QPRL + planner avoiding hazards (reach 2)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 2.0, avoid_hazards: true}
  qprl-planner-safe-r4:
    label: QPRL + planner avoiding hazards (reach 4)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 4.0, avoid_hazards: true}
  qprl-planner-safe-r5:
    label: QPRL + planner avoiding hazards (reach 5)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 5.0, avoid_hazards: true}
  qprl-planner-walls-r4:
    label: QPRL + planner avoiding hazards and walls (reach 4)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 4.0, avoid_hazards: true, data_support: 0.2}
  qprl-planner-safe-r4-lookahead:
    label: QPRL + planner avoiding hazards (reach 4) + braking lookahead
    evaluates: qprl
    planner: {landmarks: 2000, reach: 4.0, avoid_hazards: true}
    shield: {lookahead: 25}
  qprl-route:
    label: QPRL on the oracle's route (upper bound)
    evaluates: qprl
    oracle_route: 1.5
tables:
  table1:
    kind: main
    title: "PointMaze Medium (asymmetric): the planner at 10,000 steps, 5 seeds"
    methods: [qprl, qprl-lookahead, qprl-planner, qprl-planner-safe, qprl-planner-safe-lookahead,
              qprl-planner-gcbc-safe, qprl-route, qrl, gcbc]
    datasets: [medium-asym]
    note: >-
      The planner issue's targets on Medium: QPRL + planner >= 95% success at cost / C* <=
      1.3. The headline suite's planner table (seeds 0-1, 50 episodes a run) had QPRL 85.0%
      and QPRL + planner (reach 3) 98.0% at 1.27.
  planner:
    kind: planner
    title: "What planning costs on Medium, 2,000 landmarks"
    methods: [qprl-planner, qprl-planner-safe, qprl-planner-gcbc-safe]
    datasets: [medium-asym]
  safety:
    kind: safety
    title: "Hazards on Medium with the planner, at 10,000 steps"
    methods: [qprl, qprl-lookahead, qprl-planner, qprl-planner-safe,
              qprl-planner-safe-lookahead, qprl-planner-gcbc-safe, gcbc]
    datasets: [medium-asym]
    reference: qprl
  table4:
    kind: paired
    title: "Cost / C* against QPRL on the episodes both solved (Medium, 10,000 steps)"
    methods: [qprl, qrl, gcbc]
    datasets: [medium-asym]
    reference: qprl
  reach:
    kind: main
    title: "The planner's reach on Medium (round the hazards, 10,000-step checkpoints, 5 seeds)"
    methods: [qprl, qprl-planner-safe-r2, qprl-planner-safe, qprl-planner-safe-r4,
              qprl-planner-safe-r5, qprl-planner-safe-r4-lookahead, qprl-planner-walls-r4,
              qprl-route]
    datasets: [medium-asym]
    note: >-
      Reach is the learned distance (cost units) within which the actor chases a waypoint, or
      the goal itself, alone. The reach was chosen on these same seeds: the headline suite's
      planner-safe table carries reach 4 to UMaze and Large.
