# Data efficiency on PointMaze Medium (asymmetric): the same methods and budget as
# eval/suites/pointmaze-medium-fixes.yaml on a 300k-step dataset (ids get a "-300k" suffix).
#   qprl bench --suite eval/suites/pointmaze-medium-data-300k.yaml
# The 1M-step column of the curve is eval/results/pointmaze-medium-fixes/.
name: pointmaze-medium-data-300k
dataset_suffix: "300k"
description: >-
  QPRL and QRL (with the actor's own future goals) and GCBC on a 300k-step PointMaze Medium
  dataset: the offline reading of the paper's steps to 95% success.
seeds: [0, 1]
budget:
  max_steps: 5000
  batch_size: 256
  dataset_steps: 300000
training:
  checkpoint_every: 1000
  periodic_eval_every: 0
evaluation:
  episodes_per_task: 10
  random_goals: 0
  figures: false
datasets:
  medium-asym:
    recipe: datasets/pointmaze-medium.yaml
    dataset_id: qprl/pointmaze-medium-asym-v0
    protocol: eval/pointmaze-medium.yaml
    label: Medium (300k steps)
methods:
  qprl-actor-geometric:
    label: QPRL + actor geometric future goals
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
  qrl-actor-geometric:
    label: QRL + actor geometric future goals
    config: "trainers/qrl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
tables:
  table1:
    kind: main
    title: "PointMaze Medium (asymmetric) from 300k dataset steps, 5,000 gradient steps"
    methods: [qprl-actor-geometric, qrl-actor-geometric, gcbc]
    datasets: [medium-asym]
