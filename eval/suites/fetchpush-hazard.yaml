# FetchPush's hazard strip: does routing the object round it, as the planner does for the ball
# in PointMaze, take the entries away? The strip (datasets/costs/fetchpush-asym.yaml) lies
# across task4-hazard's straight push; every flat learner in eval/results/headline/ enters it
# on about every such episode (0.20-0.22 entries per episode over the five tasks). The planner
# rows leave out landmarks whose object lies in the strip and cut edges whose straight segment
# crosses it, so the actor is handed object positions round its ends.
#   qprl bench --suite eval/suites/fetchpush-hazard.yaml   (eval/results/fetchpush-hazard/)
# Budget. The headline budget, 10,000 steps at batch 256 (QPRL ~18 steps/s on one thread
# beside another run, ~10 minutes; QRL ~23, ~8 minutes; GCBC ~280). The planner rows train
# nothing. Stop it any time: it resumes.
name: fetchpush-hazard
description: >-
  QPRL, QRL and GCBC on FetchPush (asymmetric) at 10,000 steps, flat and with their
  planner routing the object round the hazard strip.
seeds: [0, 1, 2]
budget:
  max_steps: 10000
  batch_size: 256
  dataset_steps: 500000
training:
  checkpoint_every: 1000
  periodic_eval_every: 0
evaluation:
  episodes_per_task: 20       # x 5 tasks = 100 episodes per run
  random_goals: 0
  figures: false
datasets:
  fetchpush-asym:
    recipe: datasets/fetchpush.yaml
    dataset_id: qprl/fetchpush-asym-v0
    protocol: eval/fetchpush.yaml
    label: FetchPush
methods:
  qprl: {label: QPRL, config: "trainers/qprl-{recipe}.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-{recipe}.yaml"}
  gcbc: {label: GCBC, config: "trainers/gcbc-{recipe}.yaml"}
  # The reach is in cost units, as every planner distance is: a FetchPush step costs about
  # 0.03 and a whole task 0.2-0.5 (C*), so PointMaze's reach of 3 would cover the table and
  # send every task straight for its goal (seed 0: no waypoint handed out in 100 episodes,
  # the flat actor's 0.20 entries). At 0.2 seed 0's graph routes task4-hazard's object round
  # the strip's left end in 7 landmarks; at 0.1 in 5, on longer penalised edges; at 0.4 in 4
  # (each count from the landmark nearest the start).
  qprl-planner-safe:
    label: QPRL + planner avoiding the strip (reach 0.2)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 0.2, avoid_hazards: true}
  qprl-planner-safe-near:
    label: QPRL + planner avoiding the strip (reach 0.1)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 0.1, avoid_hazards: true}
  qprl-planner-safe-far:
    label: QPRL + planner avoiding the strip (reach 0.4)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 0.4, avoid_hazards: true}
  # Straight when clear: the flat actors solve every open push on their own, so waypoints
  # only where the straight push would cross the strip (task4-hazard), and straight for the
  # goal from wherever it is clear.
  qprl-planner-straight:
    label: QPRL + planner, straight when clear (reach 0.4)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 0.4, avoid_hazards: true, straight_when_clear: true}
  qrl-planner-straight:
    label: QRL + planner, straight when clear (reach 0.4)
    evaluates: qrl
    planner: {landmarks: 2000, reach: 0.4, avoid_hazards: true, straight_when_clear: true}
  qrl-planner-safe:
    label: QRL + planner avoiding the strip (reach 0.2)
    evaluates: qrl
    planner: {landmarks: 2000, reach: 0.2, avoid_hazards: true}
tables:
  table1:
    kind: main
    title: "FetchPush (asymmetric) at 10,000 steps, flat and routed round the hazard strip"
    methods: [qprl, qprl-planner-safe-near, qprl-planner-safe, qprl-planner-safe-far,
              qprl-planner-straight, qrl, qrl-planner-safe, qrl-planner-straight, gcbc]
    datasets: [fetchpush-asym]
    note: >-
      The safety issue's FetchPush target: QPRL's hazard entries <= 1/4 of QRL's (its
      PointMaze targets also ask for success within 5 points of QPRL alone).
  planner:
    kind: planner
    title: "What planning costs on FetchPush, 2,000 landmarks"
    methods: [qprl-planner-safe-near, qprl-planner-safe, qprl-planner-safe-far,
              qprl-planner-straight, qrl-planner-safe, qrl-planner-straight]
    datasets: [fetchpush-asym]
