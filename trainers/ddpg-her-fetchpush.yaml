# DDPG+HER with a TD3+BC regulariser on FetchPush-v4
# (a virtual incline on the table and a hazard strip; DESIGN.md section 5).
#   qprl fit --config trainers/ddpg-her-fetchpush.yaml [--trainer.max_steps=N] [--ckpt_path last]
# Dataset: qprl dataset build datasets/fetchpush.yaml (builds and relabels it).
# Every model key and its meaning: add --print_config to the command above, or read the
# dataclasses in qprl_offline/learners/ddpg_her.py.
#
# Budget (the same for every method on this task, so the comparison is fair): 20,000 gradient
# steps at batch 256, hidden width 256 (two hidden layers per MLP), as in
# trainers/qprl-fetchpush.yaml.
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
        save_dir: runs/ddpg-her-fetchpush
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/ddpg-her-fetchpush
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: runs/ddpg-her-fetchpush/checkpoints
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
      # TD targets never below minus the observed cost to a goal later in the same
      # trajectory (it is in every batch), so value reaches the push's end at once.
      trajectory_bound: true
    actor:
      # Behaviour cloning weighted 2.5 against the normalised Q term: at 0.1 and 0.4 the Q
      # gradient holds the gripper still and both HER baselines score 0%; at 2.5 DDPG+HER
      # reaches 96 ± 3% and SAC+HER 91 ± 1% (5,000 steps, 2 seeds, eval/results/fetchpush-her).
      alpha_bc: 2.5
data:
  dataset_id: qprl/fetchpush-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
  # The actor trains on future states of its own trajectory, so BC clones actions that were
  # heading for their goal (as the QPRL and QRL configs do).
  actor_goals: future_geometric
