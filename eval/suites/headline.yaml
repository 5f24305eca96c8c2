# The headline benchmark at 10,000 gradient steps: every method on UMaze, Medium, Large and
# FetchPush with asymmetric costs, and the planner rows on Medium and Large.
#   qprl bench --suite eval/suites/headline.yaml              (writes eval/results/headline/)
#   qprl bench --suite eval/suites/headline.yaml --dry-run    (what would run)
# Table 1: QPRL and QRL with 5 seeds, GCBC, DDPG+HER and SAC+HER with 3 (Contrastive RL stays
# in the 5,000-step tables). Table 4: cost / C* of QRL and GCBC against QPRL on the episodes
# both solved. Planner table: the same QPRL and QRL checkpoints evaluated flat, with the
# learned-landmark planner (reach 3 and 5 in the model's units, and the learned distance of
# 40 logged steps, which means the same for both learners; 2,000 landmarks) and along the
# oracle's optimal route (the upper bound of any planner for that actor); these rows train
# nothing.
# planner-safe table: the QPRL checkpoints with the planner routed round the hazards at reach
# 3 and 4, behind the braking lookahead and with the same seed's GCBC following the routes,
# on UMaze, Medium and Large (no training, but GCBC seeds 3-4 for their controller rows).
#
# Budget. Measured two-up, one thread each (eval/results/pointmaze-medium-fixes/table1.md):
# QPRL 26-29, QRL 34-36, GCBC ~430 gradient steps/s, so 10,000 steps are ~6 CPU-minutes of
# QPRL training, well inside the 30 CPU-minutes a run may take. The cap itself (~50,000 QPRL
# steps) would make the 72 training runs below ~25 hours on this 2-core machine; 10,000
# steps (twice the 5,000-step tables in eval/results/pointmaze and fetchpush, which stay as
# they are) keep the whole suite near 4 hours with --jobs 2. Actor goals: the shipped
# QPRL and QRL configs now train the actor on future goals of its own trajectory.
# Stop it any time: it resumes, and the tables show what finished.
# Keys: qprl_offline/bench/suite.py (unknown keys are errors).
name: headline
description: >-
  QPRL against QRL, GCBC, DDPG+HER and SAC+HER on PointMaze UMaze, Medium, Large and
  FetchPush with asymmetric costs and hazards at 10,000 gradient steps, with planner and
  oracle-route evaluations of the QPRL and QRL checkpoints.
seeds: [0, 1, 2, 3, 4]
budget:
  max_steps: 10000
  batch_size: 256
  dataset_steps: 1000000 # D4RL Maze2D size; FetchPush sets its own below
training:
  checkpoint_every: 1000
  periodic_eval_every: 1000  # eval/success learning curves (and the late-training swing)
  periodic_eval_episodes: 2  # x 5 tasks = 10 episodes per point
evaluation:
  episodes_per_task: 10      # x 5 tasks = 50 episodes per run
  random_goals: 0
  figures: false
datasets:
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
  large-asym:
    recipe: datasets/pointmaze-large.yaml
    dataset_id: qprl/pointmaze-large-asym-v0
    protocol: eval/pointmaze-large.yaml
    label: Large
  fetchpush-asym:
    recipe: datasets/fetchpush.yaml
    dataset_id: qprl/fetchpush-asym-v0
    protocol: eval/fetchpush.yaml
    steps: 500000            # the recipe's default
    label: FetchPush
methods:
  qprl: {label: QPRL, config: "trainers/qprl-{recipe}.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-{recipe}.yaml"}
  gcbc: {label: GCBC, config: "trainers/gcbc-{recipe}.yaml", seeds: [0, 1, 2]}
  ddpg-her: {label: DDPG+HER, config: "trainers/ddpg-her-{recipe}.yaml", seeds: [0, 1, 2]}
  sac-her: {label: SAC+HER, config: "trainers/sac-her-{recipe}.yaml", seeds: [0, 1, 2]}
  qprl-planner:
    label: QPRL + planner (reach 3)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0}
  qprl-planner-r5:
    label: QPRL + planner (reach 5)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 5.0}
  qprl-route:
    label: QPRL on the oracle's route (upper bound)
    evaluates: qprl
    oracle_route: 1.5
  qrl-planner:
    label: QRL + planner (reach 3)
    evaluates: qrl
    planner: {landmarks: 2000, reach: 3.0}
  qprl-planner-steps:
    label: QPRL + planner (reach 40 data steps)
    evaluates: qprl
    planner: {landmarks: 2000, reach_steps: 40}
  qrl-planner-steps:
    label: QRL + planner (reach 40 data steps)
    evaluates: qrl
    planner: {landmarks: 2000, reach_steps: 40}
  # The planner as the later suites run it: landmarks inside hazards left out and edges that
  # cross one cut (avoid_hazards), at reach 3 and 4; and the braking lookahead (qprl eval
  # --shield-lookahead 25) behind the flat actor and behind the reach-4 planner. Reach 4 was
  # picked on Medium's seeds 0-4 of eval/suites/pointmaze-medium-planner.yaml (reach 2, 3, 4,
  # 5 with avoid_hazards); UMaze and Large are the check that it carries over.
  qprl-planner-safe:
    label: QPRL + planner avoiding hazards (reach 3)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 3.0, avoid_hazards: true}
  qprl-planner-safe-r4:
    label: QPRL + planner avoiding hazards (reach 4)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 4.0, avoid_hazards: true}
  qprl-planner-safe-r4-lookahead:
    label: QPRL + planner avoiding hazards (reach 4) + braking lookahead
    evaluates: qprl
    planner: {landmarks: 2000, reach: 4.0, avoid_hazards: true}
    shield: {lookahead: 25}
  # The same at reach 4, where neither an edge nor the straight run for the goal may leave the
  # data (data_support 0.2: a wall's middle holds no logged state). Downhill a reach in cost
  # units spans more of the maze, and without the test the actor ran for goals behind walls.
  qprl-planner-walls-r4:
    label: QPRL + planner avoiding hazards and walls (reach 4)
    evaluates: qprl
    planner: {landmarks: 2000, reach: 4.0, avoid_hazards: true, data_support: 0.2}
  qprl-planner-gcbc-safe-r4:
    label: QPRL's planner avoiding hazards (reach 4) + GCBC following
    evaluates: qprl
    planner: {landmarks: 2000, reach: 4.0, avoid_hazards: true}
    controller: gcbc
  # QRL's distance plans too, with the same tests. Its d overestimates short distances more
  # than QPRL's, so its reach is set from the data (the median d of logged states 40 steps
  # apart) rather than in cost units; GCBC follows its routes as it follows QPRL's.
  qrl-planner-walls-steps:
    label: QRL + planner avoiding hazards and walls (reach 40 data steps)
    evaluates: qrl
    planner: {landmarks: 2000, reach_steps: 40, avoid_hazards: true, data_support: 0.2}
  qrl-planner-gcbc-walls-steps:
    label: QRL's planner avoiding hazards and walls (reach 40 data steps) + GCBC following
    evaluates: qrl
    planner: {landmarks: 2000, reach_steps: 40, avoid_hazards: true, data_support: 0.2}
    controller: gcbc
  qprl-lookahead:
    label: QPRL + braking lookahead (25 steps)
    evaluates: qprl
    shield: {lookahead: 25}
tables:
  table1:
    kind: main
    title: "Headline (asymmetric costs, 10,000 steps)"
    methods: [qprl, qrl, gcbc, ddpg-her, sac-her]
    datasets: [umaze-asym, medium-asym, large-asym, fetchpush-asym]
  table4:
    kind: paired
    title: "Table 4 (10,000 steps): cost / C* against QPRL on the episodes both solved"
    methods: [qprl, qrl, gcbc]
    datasets: [umaze-asym, medium-asym, large-asym, fetchpush-asym]
    reference: qprl
  planner:
    kind: main
    title: "Planning over the learned distance (10,000-step checkpoints, no extra training)"
    methods: [qprl, qprl-planner, qprl-planner-r5, qprl-planner-steps, qprl-route, qrl,
              qrl-planner, qrl-planner-steps]
    datasets: [medium-asym, large-asym]
  planner-safe:
    kind: main
    title: "The planner round hazards, and the braking lookahead (10,000-step checkpoints, no extra training)"
    methods: [qprl, qprl-lookahead, qprl-planner-safe, qprl-planner-safe-r4,
              qprl-planner-safe-r4-lookahead, qprl-planner-walls-r4,
              qprl-planner-gcbc-safe-r4, qprl-route]
    datasets: [umaze-asym, medium-asym, large-asym]
  planner-qrl:
    kind: main
    title: "Planning over QRL's distance (10,000-step checkpoints, no extra training)"
    methods: [qrl, qrl-planner-walls-steps, qrl-planner-gcbc-walls-steps, gcbc]
    datasets: [umaze-asym, medium-asym, large-asym]
