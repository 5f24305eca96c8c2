# QPRL on PointMaze UMaze with asymmetric terrain and hazards
# (DESIGN.md section 4).
#   qprl fit --config trainers/qprl-pointmaze-umaze.yaml
#   add --trainer.max_steps=N to change the budget, --ckpt_path last to resume the run.
# Dataset: qprl dataset build datasets/pointmaze-umaze.yaml (builds it and relabels it).
# Every model key and its meaning: qprl fit --print_config, or the dataclasses in
# qprl_offline/learners/qprl.py. Distances are in units of the dataset's median step cost.
#
# Budget: chosen for ~10 minutes on this 2-core CPU. At this size (width 256, latent 128,
# IQE 128/16, batch 256) training runs at ~30 steps/s through Lightning on 2 threads when the
# machine is otherwise idle (scripts/bench_train.py; a 12000-step fit took 369 s), so 20000
# steps, the budget every baseline config shares, take ~10-11 min plus ~15 s of start-up.
# On a 300k-step UMaze asym dataset this config gave, on eval/pointmaze-umaze.yaml (50 task
# episodes): 3000 steps -> 0.86 success, cost / C* 1.69, 0.2 hazard entries per episode;
# 7000 -> 0.88, 1.25, 0.0; 8000 -> 0.94 (random goals 0.95), 1.41, 0.0, with
# Spearman(d, C*) 0.85 and Spearman(Phi, elevation) 0.995; the full 20000 steps (`qprl demo`,
# seed 0) -> 0.92, 1.48, 0.0: eval/results/demo-pointmaze-umaze. Useful after ~3000 steps.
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
        save_dir: runs/qprl-pointmaze-umaze
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/qprl-pointmaze-umaze
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        # Fixed folder, so `--ckpt_path last` resumes the run from last.ckpt.
        dirpath: runs/qprl-pointmaze-umaze/checkpoints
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
      push_offset: 500.0
      trajectory: one_sided
    actor:
      alpha_bc: 0.3
      lyapunov: true
      lyapunov_epsilon: 5.0
    shield:
      enabled: false
data:
  dataset_id: qprl/pointmaze-umaze-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
  # The actor trains on future states of its own trajectory (geometric offset), not on the
  # critic's goal mixture, whose current and random goals teach the logged action for a goal
  # it was not heading to. Medium, 5,000 steps, 2 seeds: QPRL 71 -> 92%, QRL 52 -> 84%;
  # FetchPush QPRL 38 -> 100% (eval/results/pointmaze-medium-fixes, fetchpush-fixes). The
  # critic's goals are unchanged.
  actor_goals: future_geometric
