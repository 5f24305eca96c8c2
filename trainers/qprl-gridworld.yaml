# QPRL on the 20x20 Asymmetric GridWorld (Discrete(4) moves, climb 2 / flat 1 / descend 0.5, hazard cells).
#   qprl fit --config trainers/qprl-gridworld.yaml [--trainer.max_steps=N] [--ckpt_path last]
# Dataset: qprl dataset build datasets/gridworld.yaml (builds it and relabels it).
# Every model key and its meaning: add --print_config, or read the dataclasses in
# qprl_offline/learners/qprl.py. The budget and widths are FetchPush's (20,000 steps,
# batch 256, width 256), shared by every method on this task.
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
        save_dir: runs/qprl-gridworld
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/qprl-gridworld
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        # Fixed folder, so `--ckpt_path last` resumes the run from last.ckpt.
        dirpath: runs/qprl-gridworld/checkpoints
        save_last: true
        every_n_train_steps: 1000
model:
  class_path: qprl_offline.learners.qprl.QPRL
  init_args:
    network:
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
      # Above the largest cost between two states of an episode, in median step costs.
      push_offset: 200.0
      trajectory: one_sided
    actor:
      alpha_bc: 0.3
      lyapunov: true
      lyapunov_epsilon: 5.0
    shield:
      enabled: false
data:
  dataset_id: qprl/gridworld-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
  # The actor trains on future states of its own trajectory (geometric offset), not on the
  # critic's goal mixture, whose current and random goals teach the logged action for a goal
  # it was not heading to. Medium, 5,000 steps, 2 seeds: QPRL 71 -> 92%, QRL 52 -> 84%;
  # FetchPush QPRL 38 -> 100% (eval/results/pointmaze-medium-fixes, fetchpush-fixes).
  actor_goals: future_geometric
