# The constraint-cost critic Q_c(s, a) on PointMaze Giant (OGBench's giant layout) (asymmetric terrain and hazards):
# the discounted chance of entering a hazard soon, learned from the logged hazard entries.
# It is not a policy; it shields one at evaluation:
#   qprl fit --config trainers/constraint-critic-pointmaze-giant.yaml
#   qprl eval POLICY.ckpt --shield-critic runs/constraint-critic-pointmaze-giant/checkpoints/last.ckpt
# Dataset: qprl dataset build datasets/pointmaze-giant.yaml (builds and relabels it).
# Every key: qprl fit --print_config, or the dataclasses in
# qprl_offline/learners/constraint_critic.py (gamma 0.95: a 20-step horizon, the steps the
# ball needs to brake from its top speed).
seed_everything: 0
trainer:
  accelerator: cpu
  devices: 1
  max_steps: 10000
  log_every_n_steps: 50
  enable_progress_bar: true
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args:
        save_dir: runs/constraint-critic-pointmaze-giant
        name: csv
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: runs/constraint-critic-pointmaze-giant/checkpoints
        save_last: true
        every_n_train_steps: 1000
model:
  class_path: qprl_offline.learners.constraint_critic.ConstraintCritic
  init_args:
    critic:
      hidden: [256, 256]
      gamma: 0.95
      expectile: 0.1
data:
  dataset_id: qprl/pointmaze-giant-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
  # Entries are rare (about 0.1% of steps): draw the 20 steps before each one 10x as often.
  # This reweights where the critic is fitted, not its targets, so Q_c keeps its meaning.
  hazard_oversample: 10.0
  hazard_window: 20
