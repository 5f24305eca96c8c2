# QPRL on PointMaze Large with the symmetric twin cost (same terrain, direction-free) (DESIGN.md section 4).
#   qprl fit --config trainers/qprl-pointmaze-large-sym.yaml [--trainer.max_steps=N] [--ckpt_path last]
# Dataset: qprl dataset build datasets/pointmaze-large.yaml (builds and relabels it).
# Every model key and its meaning: qprl fit --print_config, or the dataclasses in
# qprl_offline/learners/qprl.py. Distances are in median step costs of the dataset.
#
# Budget: BUDGET_PLACEHOLDER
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
        save_dir: runs/qprl-pointmaze-large-sym
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/qprl-pointmaze-large-sym
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: runs/qprl-pointmaze-large-sym/checkpoints
        save_last: true
        every_n_train_steps: 1000
model:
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
    push_offset: 1500.0
    trajectory: one_sided
  actor:
    alpha_bc: 0.1
    lyapunov: true
data:
  dataset_id: qprl/pointmaze-large-sym-v0
  batch_size: 256
  steps_per_epoch: 1000
