# The critic-side causes of issue "value learners that beat behaviour cloning", measured one
# at a time on PointMaze Medium and Large (asymmetric costs) at the 5,000-step budget, around
# the shipped QPRL configs (the actor on geometric future goals of its own trajectory):
#   qprl bench --suite eval/suites/pointmaze-critic-fixes.yaml   (eval/results/pointmaze-critic-fixes/)
# Rows: the latent model trained in the learned distance (QRL's dynamics term, both ways, beside
# the paper's L2 + InfoNCE), OGBench's LayerNorm + GELU, a smaller IQE (64 x 8, OGBench's), and
# the weight of the squared trajectory-cost residual ten times up and down (the large-distance
# term that could outweigh the bounded push), and on the actor's side its d term scaled per
# pair instead of by the batch mean (actor.normalize_per_sample).
name: pointmaze-critic-fixes
description: >-
  One-change-at-a-time study of QPRL's latent model loss, network capacity and loss scales on
  PointMaze Medium and Large with asymmetric terrain costs and hazards, against GCBC.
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
  large-asym:
    recipe: datasets/pointmaze-large.yaml
    dataset_id: qprl/pointmaze-large-asym-v0
    protocol: eval/pointmaze-large.yaml
    label: Large
methods:
  qprl: {label: QPRL (shipped), config: "trainers/qprl-pointmaze-{maze}.yaml"}
  qprl-qm-dynamics:
    label: QPRL + dynamics in d
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    model: {dynamics: {quasimetric_weight: 1.0}}
  qprl-ln-gelu:
    label: QPRL + LayerNorm + GELU
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    model: {network: {layer_norm: true, activation: gelu}}
  qprl-iqe-64x8:
    label: QPRL, IQE 64 x 8
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    model: {network: {head_dim: 64, head_components: 8}}
  qprl-traj-up:
    label: QPRL, trajectory weight 0.1
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    model: {critic: {trajectory_weight: 0.1}}
  qprl-traj-down:
    label: QPRL, trajectory weight 0.001
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    model: {critic: {trajectory_weight: 0.001}}
  qprl-per-sample:
    label: QPRL, actor's d scaled per pair
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    model: {actor: {normalize_per_sample: true}}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
tables:
  table1:
    kind: main
    title: "PointMaze (asymmetric): QPRL's critic, one change at a time, 5,000 steps"
    methods: [qprl, qprl-qm-dynamics, qprl-ln-gelu, qprl-iqe-64x8, qprl-traj-up, qprl-traj-down,
              qprl-per-sample, gcbc]
    datasets: [medium-asym, large-asym]
