# QRL (Wang et al., 2023) on PointMaze Giant (OGBench's giant layout)
# (asymmetric terrain and hazards; DESIGN.md section 5).
#   qprl fit --config trainers/qrl-pointmaze-giant.yaml [--trainer.max_steps=N] [--ckpt_path last]
# Dataset: qprl dataset build datasets/pointmaze-giant.yaml (builds and relabels it).
# Every model key and its meaning: add --print_config to the command above, or read the
# dataclasses in qprl_offline/learners/qrl.py.
# Distances are in median step costs of the dataset (push_offset as QPRL's).
#
# Budget (the same for every method on this maze, so the comparison is fair): 20,000 gradient
# steps at batch 256, hidden width 256 (two hidden layers per MLP), as in
# trainers/qprl-pointmaze-giant.yaml.
seed_everything: 0
trainer:
  accelerator: cpu
  devices: 1
  max_steps: 20000
  log_every_n_steps: 50
  enable_progress_bar: true
  logger:
    - class_path: lightning.pytorch.loggers.CSVLogger
      init_args:
        save_dir: runs/qrl-pointmaze-giant
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/qrl-pointmaze-giant
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: runs/qrl-pointmaze-giant/checkpoints
        save_last: true
        every_n_train_steps: 1000
model:
  class_path: qprl_offline.learners.qrl.QRL
  init_args:
    network:
      latent_dim: 128
      encoder_hidden: [256, 256]
      transition_hidden: [256, 256]
      head: iqe
      head_dim: 128
      head_components: 16
      head_hidden: [256]
      actor_hidden: [256, 256]
    critic:
      push_beta: 0.01
      # Large's 1,500 scaled by the largest C* between free cells: 34.2 here, 20.8 on Large.
      push_offset: 2500.0
      epsilon: 0.25
    actor:
      alpha_bc: 0.1
data:
  dataset_id: qprl/pointmaze-giant-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
  # The actor trains on future states of its own trajectory (geometric offset), not on the
  # critic's goal mixture, whose current and random goals teach the logged action for a goal
  # it was not heading to. Medium, 5,000 steps, 2 seeds: QPRL 71 -> 92%, QRL 52 -> 84%;
  # FetchPush QPRL 38 -> 100% (eval/results/pointmaze-medium-fixes, fetchpush-fixes). The
  # critic's goals are unchanged. On Large the flat actor loses by it (QPRL 24 -> 4%, seed 0)
  # but carries the planner's routes (46% with `qprl eval --planner`, eval/results/
  # pointmaze-large-planner): long tasks are the planner's job.
  actor_goals: future_geometric
