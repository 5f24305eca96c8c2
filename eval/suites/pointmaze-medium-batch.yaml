# Batch-size sensitivity of QPRL on PointMaze Medium (asymmetric), the third axis of the
# paper's appendix G beside eval/suites/pointmaze-medium-sensitivity.yaml (learning rate and
# eps): the shipped QPRL config at batch 128, 256 (the default) and 512, 5,000 steps each, 2
# seeds per value. The step count is fixed, so batch 512 sees twice the samples of 256 and
# costs about twice its CPU time (the table's speed lines say how much).
#   qprl bench --suite eval/suites/pointmaze-medium-batch.yaml   (eval/results/pointmaze-medium-batch/)
name: pointmaze-medium-batch
description: >-
  Batch size of QPRL on PointMaze Medium with asymmetric terrain costs, at a fixed number of
  gradient steps.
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
  batch-128:
    label: "batch 128"
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    batch_size: 128
  batch-256:
    label: "batch 256 (shipped)"
    config: "trainers/qprl-pointmaze-{maze}.yaml"
  batch-512:
    label: "batch 512"
    config: "trainers/qprl-pointmaze-{maze}.yaml"
    batch_size: 512
tables:
  table1:
    kind: main
    title: "QPRL batch size on PointMaze Medium (asymmetric), 5,000 steps"
    methods: [batch-128, batch-256, batch-512]
    datasets: [medium-asym]
