# QPRL on FetchPush-v4 with a virtual incline on the table and a hazard strip
# (DESIGN.md section 4).
#   qprl fit --config trainers/qprl-fetchpush.yaml
#   add --trainer.max_steps=N to change the budget, --ckpt_path last to resume the run.
# Dataset: qprl dataset build datasets/fetchpush.yaml (builds it and relabels it).
# Every model key and its meaning: qprl fit --print_config, or the dataclasses in
# qprl_offline/learners/qprl.py. Distances are in units of the dataset's median step cost.
#
# Budget: the network, batch and step count every method shares (20000 steps, batch 256,
# width 256), as on PointMaze; FetchPush observations are 25-d instead of 4-d, which costs
# little at this width. Results at the benchmark budget: eval/results/fetchpush/.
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
        save_dir: runs/qprl-fetchpush
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/qprl-fetchpush
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        # Fixed folder, so `--ckpt_path last` resumes the run from last.ckpt.
        dirpath: runs/qprl-fetchpush/checkpoints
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
      # Above the largest cost between two states of a 50-step push episode, in median steps.
      push_offset: 200.0
      trajectory: one_sided
    actor:
      alpha_bc: 0.3
      lyapunov: true
      lyapunov_epsilon: 5.0
    shield:
      enabled: false
data:
  dataset_id: qprl/fetchpush-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
  # The actor trains on future states of its own trajectory (geometric offset), not on the
  # critic's goal mixture, whose current and random goals teach the logged action for a goal
  # it was not heading to. Medium, 5,000 steps, 2 seeds: QPRL 71 -> 92%, QRL 52 -> 84%;
  # FetchPush QPRL 38 -> 100% (eval/results/pointmaze-medium-fixes, fetchpush-fixes). The
  # critic's goals are unchanged.
  actor_goals: future_geometric
