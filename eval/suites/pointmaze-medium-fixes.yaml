# What holds the value learners back on PointMaze Medium (asymmetric costs), one change at a
# time, at the 5,000-step budget of eval/suites/pointmaze.yaml (same dataset, same protocol):
#   qprl bench --suite eval/suites/pointmaze-medium-fixes.yaml   (eval/results/pointmaze-medium-fixes/)
# Each QPRL row adds one change to the shipped config: the actor's own future goals (the
# critic keeps its goal mixture; uniform over the rest of the trajectory, or at a geometric
# offset), log-parameterised multipliers with a floor, episodes chained into the collection
# run they came from, and the waypoint planner at evaluation.
name: pointmaze-medium-fixes
description: >-
  One-change-at-a-time study of the value learners' actor goals, dual multipliers and
  trajectory chaining on PointMaze Medium with asymmetric terrain costs and hazards.
seeds: [0, 1]
budget:
  max_steps: 5000
  batch_size: 256
  dataset_steps: 1000000
training:
  checkpoint_every: 1000
  periodic_eval_every: 500
  periodic_eval_episodes: 1
evaluation:
  episodes_per_task: 10
  random_goals: 0
  figures: false
datasets:
  medium-asym:
    recipe: datasets/pointmaze-medium.yaml
    dataset_id: qprl/pointmaze-medium-asym-v0
    protocol: eval/pointmaze-medium.yaml
    label: Medium
methods:
  qprl: {label: QPRL (critic's goals), config: "trainers/qprl-pointmaze-{maze}.yaml", data: {actor_goals: same}}
  qprl-actor-future:
    label: QPRL + actor future goals
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_uniform}
  qprl-actor-geometric:
    label: QPRL + actor geometric future goals
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
  qprl-actor-future-log:
    label: QPRL + actor future goals + log multipliers
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_uniform}
    model: {critic: {multiplier_mode: log}, actor: {multiplier_mode: log}}
  qprl-actor-future-chain:
    label: QPRL + actor future goals + chained episodes
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_uniform, chain_episodes: true}
  qprl-actor-geometric-log:
    label: QPRL + actor geometric future goals + log multipliers
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
    model: {critic: {multiplier_mode: log}, actor: {multiplier_mode: log}}
  qprl-actor-geometric-chain:
    label: QPRL + actor geometric future goals + chained episodes
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric, chain_episodes: true}
  qprl-actor-geometric-planner:
    label: QPRL + actor geometric future goals + planner
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
    planner: {landmarks: 2000, reach: 5.0}
  qrl: {label: QRL (critic's goals), config: "trainers/qrl-pointmaze-{maze}.yaml", data: {actor_goals: same}}
  qrl-actor-future:
    label: QRL + actor future goals
    config: "trainers/qrl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_uniform}
  qrl-actor-geometric:
    label: QRL + actor geometric future goals
    config: "trainers/qrl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
tables:
  table1:
    kind: main
    title: "PointMaze Medium (asymmetric): one change at a time, 5,000 steps"
    methods: [qprl, qprl-actor-future, qprl-actor-geometric, qprl-actor-future-log,
              qprl-actor-geometric-log, qprl-actor-future-chain, qprl-actor-geometric-chain,
              qprl-actor-geometric-planner, qrl, qrl-actor-future, qrl-actor-geometric, gcbc]
    datasets: [medium-asym]
