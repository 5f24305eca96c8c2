# Contrastive RL + BC (Eysenbach et al., 2022) on PointMaze Giant (OGBench's giant layout)
# (asymmetric terrain and hazards; DESIGN.md section 5).
#   qprl fit --config trainers/crl-pointmaze-giant.yaml [--trainer.max_steps=N] [--ckpt_path last]
# Dataset: qprl dataset build datasets/pointmaze-giant.yaml (builds and relabels it).
# Every model key and its meaning: add --print_config to the command above, or read the
# dataclasses in qprl_offline/learners/crl.py.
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
        save_dir: runs/crl-pointmaze-giant
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/crl-pointmaze-giant
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: runs/crl-pointmaze-giant/checkpoints
        save_last: true
        every_n_train_steps: 1000
model:
  class_path: qprl_offline.learners.crl.CRL
  init_args:
    network:
      latent_dim: 128
      critic_hidden: [256, 256]
      critics: 2
      actor_hidden: [256, 256]
    critic:
      loss: infonce
    actor:
      alpha_bc: 0.1
data:
  dataset_id: qprl/pointmaze-giant-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
  # Future goals only: the contrastive positives / BC targets (OGBench's choice for this method).
  p_current: 0.0
  p_future: 1.0
  p_random: 0.0
