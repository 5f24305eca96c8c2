# QPRL on PointMaze Large with the Lyapunov layer on the constraint-cost critic Q_c
# (actor.lyapunov_signal: constraint_critic), the settings of trainers/qprl-qc-pointmaze-medium.yaml
# on the Large maze: the actor may not pick an action whose discounted chance of a hazard entry
# exceeds delta = 0.05, or the lowest chance any action has there; Q_c is trained beside the
# critic from the logged entries, which the sampler draws 10x as often (the 20 steps before
# each). Measured in eval/suites/pointmaze-safety.yaml.
#   qprl fit --config trainers/qprl-qc-pointmaze-large.yaml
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
        save_dir: runs/qprl-qc-pointmaze-large
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/qprl-qc-pointmaze-large
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        # Fixed folder, so `--ckpt_path last` resumes the run from last.ckpt.
        dirpath: runs/qprl-qc-pointmaze-large/checkpoints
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
      push_offset: 1500.0
      trajectory: one_sided
    actor:
      alpha_bc: 0.3
      lyapunov: true
      lyapunov_epsilon: 5.0
      lyapunov_signal: constraint_critic
      constraint_delta: 0.05
      lyapunov_tolerance: 0.002
      multiplier_mode: log   # lambda = exp(raw), floored: it cannot die while entries are rare
    shield:
      enabled: false
data:
  dataset_id: qprl/pointmaze-large-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
  # The actor trains on future states of its own trajectory (geometric offset), not on the
  # critic's goal mixture, whose current and random goals teach the logged action for a goal
  # it was not heading to. Medium, 5,000 steps, 2 seeds: QPRL 71 -> 92%, QRL 52 -> 84%;
  # FetchPush QPRL 38 -> 100% (eval/results/pointmaze-large-fixes, fetchpush-fixes). The
  # critic's goals are unchanged.
  actor_goals: future_geometric
  hazard_oversample: 10.0
  hazard_window: 20
