# QPRL on PointMaze Giant (OGBench's giant layout) with asymmetric terrain and hazards
# (DESIGN.md section 4).
#   qprl fit --config trainers/qprl-pointmaze-giant.yaml
#   add --trainer.max_steps=N to change the budget, --ckpt_path last to resume the run.
# Dataset: qprl dataset build datasets/pointmaze-giant.yaml (builds it and relabels it).
# Every model key and its meaning: qprl fit --print_config, or the dataclasses in
# qprl_offline/learners/qprl.py. Distances are in units of the dataset's median step cost.
#
# Budget: the same network, batch and speed as the UMaze config (~32 steps/s through Lightning on
# 2 threads here), so 20000 steps take ~10 min; not tuned or evaluated at this budget yet.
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
        save_dir: runs/qprl-pointmaze-giant
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/qprl-pointmaze-giant
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        # Fixed folder, so `--ckpt_path last` resumes the run from last.ckpt.
        dirpath: runs/qprl-pointmaze-giant/checkpoints
        save_last: true
        every_n_train_steps: 1000
model:
  class_path: qprl_offline.learners.qprl.QPRL
  init_args:
    network:
      # The issue's reference size: width 256, latent 128, IQE 128/16.
      latent_dim: 128
      encoder_hidden: [256, 256]
      transition_hidden: [256, 256]
      potential_hidden: [256]
      head: iqe
      head_dim: 128
      head_components: 16
      head_hidden: [256]
      actor_hidden: [256, 256]
    critic:
      # Above the largest optimal cost between two states of this maze, in median steps.
      # Large's 1,500 scaled by the largest C* between free cells: 34.2 here, 20.8 on Large.
      push_offset: 2500.0
      trajectory: one_sided
    actor:
      alpha_bc: 0.3
      lyapunov: true
      lyapunov_epsilon: 5.0
    shield:
      enabled: false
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
