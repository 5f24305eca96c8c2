# Long routes on PointMaze Large (asymmetric costs) at the 5,000-step budget: the actor's own
# future goals, episodes chained into their collection run, and test-time waypoint planning
# over the learned distance (qprl eval --planner), against GCBC:
#   qprl bench --suite eval/suites/pointmaze-large-planner.yaml  (eval/results/pointmaze-large-planner/)
# A planner row trains the same config with the same seed as its plain row (training is
# deterministic), then evaluates it with the planner.
name: pointmaze-large-planner
description: >-
  Flat actors against waypoint planning over the learned quasimetric on PointMaze Large with
  asymmetric terrain costs and hazards.
seeds: [0]
budget:
  max_steps: 5000
  batch_size: 256
  dataset_steps: 1000000
training:
  checkpoint_every: 1000
  periodic_eval_every: 0
evaluation:
  episodes_per_task: 10
  random_goals: 0
  figures: false
datasets:
  large-asym:
    recipe: datasets/pointmaze-large.yaml
    dataset_id: qprl/pointmaze-large-asym-v0
    protocol: eval/pointmaze-large.yaml
    label: Large
methods:
  qprl: {label: QPRL (critic's goals), config: "trainers/qprl-pointmaze-{maze}.yaml", data: {actor_goals: same}}
  qprl-geo:
    label: QPRL + actor future goals
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
  qprl-geo-chain:
    label: QPRL + actor future goals + chained episodes
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric, chain_episodes: true}
  qprl-geo-planner:
    label: QPRL + actor future goals + planner
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
    planner: {landmarks: 2000, reach: 3.0}
  qrl-geo:
    label: QRL + actor future goals
    config: "trainers/qrl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
  qrl-geo-planner:
    label: QRL + actor future goals + planner
    config: "trainers/qrl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
    planner: {landmarks: 2000, reach: 3.0}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
tables:
  table1:
    kind: main
    title: "PointMaze Large (asymmetric): flat actors and the waypoint planner, 5,000 steps"
    methods: [qprl, qprl-geo, qprl-geo-chain, qprl-geo-planner, qrl-geo, qrl-geo-planner, gcbc]
    datasets: [large-asym]
