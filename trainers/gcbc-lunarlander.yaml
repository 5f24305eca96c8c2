# GCBC on LunarLander-v3 (Discrete(4) engines) with asymmetric fuel costs and crashes as hazards.
#   qprl fit --config trainers/gcbc-lunarlander.yaml [--trainer.max_steps=N] [--ckpt_path last]
# Dataset: qprl dataset build datasets/lunarlander.yaml (builds it and relabels it).
# Every model key and its meaning: add --print_config, or read the dataclasses in
# qprl_offline/learners/gcbc.py. The budget and widths are FetchPush's (20,000 steps,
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
        save_dir: runs/gcbc-lunarlander
        name: csv
    - class_path: lightning.pytorch.loggers.TensorBoardLogger
      init_args:
        save_dir: runs/gcbc-lunarlander
        name: tb
  callbacks:
    - class_path: lightning.pytorch.callbacks.ModelCheckpoint
      init_args:
        dirpath: runs/gcbc-lunarlander/checkpoints
        save_last: true
        every_n_train_steps: 1000
model:
  class_path: qprl_offline.learners.gcbc.GCBC
  init_args:
    network:
      actor_hidden: [256, 256]
data:
  dataset_id: qprl/lunarlander-asym-v0
  batch_size: 256
  steps_per_epoch: 1000
  # Future goals only: the contrastive positives / BC targets (OGBench's choice for this method).
  p_current: 0.0
  p_future: 1.0
  p_random: 0.0
