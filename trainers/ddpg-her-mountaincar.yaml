# DDPG+HER on MountainCar-v0 (Discrete(3) pushes) with asymmetric hill effort costs.
#   qprl fit --config trainers/ddpg-her-mountaincar.yaml [--trainer.max_steps=N] [--ckpt_path last]
# Dataset: qprl dataset build datasets/mountaincar.yaml (builds it and relabels it).
# Every model key and its meaning: add --print_config, or read the dataclasses in
# qprl_offline/learners/ddpg_her.py. The budget and widths are FetchPush's (20,000 steps,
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
        save_dir: runs/ddpg-her-mountaincar
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/ddpg-her-mountaincar
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: runs/ddpg-her-mountaincar/checkpoints
        save_last: true
        every_n_train_steps: 1000
model:
  class_path: qprl_offline.learners.ddpg_her.DDPGHER
  init_args:
    network:
      critic_hidden: [256, 256]
      critics: 2
      actor_hidden: [256, 256]
    her:
      success_threshold: 0.05  # FetchPush's distance_threshold (the object within 5 cm)
      success_bonus: 1.0
      terminal_on_success: true
      gamma: 0.99
      tau: 0.005
    actor:
      alpha_bc: 0.1
data:
  dataset_id: qprl/mountaincar-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
