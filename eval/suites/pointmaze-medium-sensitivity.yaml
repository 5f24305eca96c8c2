# Hyperparameter sensitivity of QPRL on PointMaze Medium (asymmetric), after the paper's
# appendix G: learning rate and the local constraint's threshold eps, one at a time around QPRL
# with the actor's own geometric future goals, 5,000 steps, 2 seeds per value. Batch size has
# its own suite, eval/suites/pointmaze-medium-batch.yaml.
#   qprl bench --suite eval/suites/pointmaze-medium-sensitivity.yaml
# The centre row (lr 3e-4, eps 0.25, batch 256) is the pointmaze-medium-fixes suite's
# "QPRL + actor geometric future goals", trained again here without periodic evaluations.
name: pointmaze-medium-sensitivity
description: >-
  Learning rate and constraint threshold of QPRL on PointMaze Medium with
  asymmetric terrain costs, one at a time.
seeds: [0, 1]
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
  medium-asym:
    recipe: datasets/pointmaze-medium.yaml
    dataset_id: qprl/pointmaze-medium-asym-v0
    protocol: eval/pointmaze-medium.yaml
    label: Medium
methods:
  lr-1e-4:
    label: "lr 1e-4"
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
    model: {optim: {critic_lr: 1.0e-4, actor_lr: 1.0e-4}}
  lr-3e-4:
    label: "lr 3e-4 (centre)"
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
  lr-1e-3:
    label: "lr 1e-3"
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
    model: {optim: {critic_lr: 1.0e-3, actor_lr: 1.0e-3}}
  eps-0.1:
    label: "eps 0.1"
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
    model: {critic: {epsilon: 0.1}}
  eps-0.5:
    label: "eps 0.5"
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    data: {actor_goals: future_geometric}
    model: {critic: {epsilon: 0.5}}
tables:
  table1:
    kind: main
    title: "QPRL sensitivity on PointMaze Medium (asymmetric), 5,000 steps, batch 256"
    methods: [lr-1e-4, lr-3e-4, lr-1e-3, eps-0.1, eps-0.5]
    datasets: [medium-asym]
