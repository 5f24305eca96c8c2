# QPRL ablation (the paper's Table 3) on PointMaze Medium (asymmetric):
# a linear potential Phi.
#   qprl fit --config trainers/qprl-ablation-linear-phi-pointmaze-medium.yaml [--trainer.max_steps=N] [--ckpt_path last]
# Identical to trainers/qprl-pointmaze-medium.yaml except for the one switch marked below.
#
# Budget (the same for every method and ablation): 20,000 gradient steps at batch 256, hidden
# width 256, as in trainers/qprl-pointmaze-medium.yaml.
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
        save_dir: runs/qprl-ablation-linear-phi-pointmaze-medium
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/qprl-ablation-linear-phi-pointmaze-medium
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: runs/qprl-ablation-linear-phi-pointmaze-medium/checkpoints
        save_last: true
        every_n_train_steps: 1000
model:
  class_path: qprl_offline.learners.qprl.QPRL
  init_args:
    network:
      linear_potential: true  # <- the ablation switch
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
      push_offset: 1000.0
      trajectory: one_sided
    actor:
      alpha_bc: 0.3
      lyapunov: true
      lyapunov_epsilon: 5.0
    shield:
      enabled: false
data:
  dataset_id: qprl/pointmaze-medium-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
  # As in trainers/qprl-pointmaze-medium.yaml: the actor trains on future goals of its own
  # trajectory, so the ablation differs from the full method in its one switch only.
  actor_goals: future_geometric
