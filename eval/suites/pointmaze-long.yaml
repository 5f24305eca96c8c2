# Four times the main suite's budget for QPRL and QRL on Medium and Large (asymmetric):
# does the ranking hold, and are they still climbing at 20,000 gradient steps?
#   qprl bench --suite eval/suites/pointmaze-long.yaml
# One seed (about 20 min per run on one core), so read it next to the 3-seed Table 1 of
# eval/suites/pointmaze.yaml, whose data, configs and evaluation it shares.
name: pointmaze-long
description: >-
  QPRL and QRL on PointMaze Medium and Large (asymmetric) with 20,000 gradient steps, four
  times the main suite's budget, to see how far value learning gets with more steps here.
seeds: [0]
budget:
  max_steps: 20000       # the trainer configs' own default
  batch_size: 256
  dataset_steps: 1000000
training:
  checkpoint_every: 2000
  periodic_eval_every: 2000  # eval/success learning curves
  periodic_eval_episodes: 4  # x 5 tasks = 20 episodes per point
evaluation:
  episodes_per_task: 10
  random_goals: 0
  figures: true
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
  qprl: {label: QPRL, config: "trainers/qprl-pointmaze-{maze}.yaml", data: {actor_goals: same}}
  qrl: {label: QRL, config: "trainers/qrl-pointmaze-{maze}.yaml", data: {actor_goals: same}}
tables:
  table1:
    kind: main
    title: "PointMaze, asymmetric costs, 20,000 gradient steps"
    methods: [qprl, qrl]
    datasets: [medium-asym, large-asym]
    note: >-
      Against eval/results/pointmaze/table1.md (5,000 steps, 3 seeds). OGBench reports QRL at
      82% (medium) / 86% (large) on its pointmaze navigate datasets with 1M gradient steps at
      batch 1024 on a GPU.
