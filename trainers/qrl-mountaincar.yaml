# QRL on MountainCar-v0 (Discrete(3) pushes) with asymmetric hill effort costs.
#   qprl fit --config trainers/qrl-mountaincar.yaml [--trainer.max_steps=N] [--ckpt_path last]
# Dataset: qprl dataset build datasets/mountaincar.yaml (builds it and relabels it).
# Every model key and its meaning: add --print_config, or read the dataclasses in
# qprl_offline/learners/qrl.py. The budget and widths are FetchPush's (20,000 steps,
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
        save_dir: runs/qrl-mountaincar
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/qrl-mountaincar
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: runs/qrl-mountaincar/checkpoints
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
      push_offset: 1000.0
      epsilon: 0.25
    actor:
      alpha_bc: 0.1
data:
  dataset_id: qprl/mountaincar-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
  # The actor trains on future states of its own trajectory (geometric offset), not on the
  # critic's goal mixture, whose current and random goals teach the logged action for a goal
  # it was not heading to. Medium, 5,000 steps, 2 seeds: QPRL 71 -> 92%, QRL 52 -> 84%;
  # FetchPush QPRL 38 -> 100% (eval/results/pointmaze-medium-fixes, fetchpush-fixes).
  actor_goals: future_geometric
