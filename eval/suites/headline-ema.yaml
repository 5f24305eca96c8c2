# QPRL with an exponential moving average of its weights (optim.ema_decay 0.999: about the
# last 1,000 of the 10,000 steps), on the headline suite's Medium and Large data, budget,
# evaluation and seeds. The average changes nothing in training, so each run is the headline
# QPRL run of the same seed (same data, config and seed) with other weights at the end; the
# checkpoints keep the trained weights too (current_model_state).
#   qprl bench --suite eval/suites/headline-ema.yaml    (eval/results/headline-ema/)
# The trained weights' side of the comparison is eval/results/headline-rerun/table1.md.
name: headline-ema
description: >-
  QPRL on PointMaze Medium and Large (asymmetric) at 10,000 steps, evaluated and
  checkpointed with an exponential moving average of its weights.
seeds: [0, 1, 2, 3, 4]
budget:
  max_steps: 10000
  batch_size: 256
  dataset_steps: 1000000
training:
  checkpoint_every: 1000
  periodic_eval_every: 1000  # eval/success of the average, for the late-training swing
  periodic_eval_episodes: 2  # x 5 tasks = 10 episodes per point
evaluation:
  episodes_per_task: 10      # x 5 tasks = 50 episodes per run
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
  qprl-ema:
    label: QPRL, weight average (EMA 0.999)
    config: "trainers/qprl-{recipe}.yaml"
    model: {optim: {ema_decay: 0.999}}
tables:
  table1:
    kind: main
    title: "QPRL with its weights averaged (EMA 0.999), 10,000 steps, batch 256"
    methods: [qprl-ema]
    datasets: [medium-asym, large-asym]
