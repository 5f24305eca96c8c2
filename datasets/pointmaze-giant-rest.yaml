# PointMaze Giant collected as datasets/pointmaze-giant.yaml, except that after each goal the
# expert brakes to rest on it before the next, so every goal segment starts at rest, as every
# evaluation episode does (qprl dataset build datasets/pointmaze-giant-rest.yaml). The D4RL
# recipe passes the cells below the top corners only at top speed (median 5.1 along the way),
# and actors trained on it push away from a goal one cell up when at rest
# (scripts/start_from_rest.py, eval/pointmaze-giant-short.yaml).
# Keys are qprl_offline.data.recipes.Recipe's fields; unknown keys are errors.
# Relative paths are resolved against this file's folder first (then the repo root, then cwd).
dataset_id: qprl/pointmaze-giant-rest-v0
env_id: PointMaze_Large-v3
maze_map: giant
# D4RL Maze2D size; override with --steps (tests use a few thousand).
total_steps: 1000000
# Cap on one goal segment; the expert reaches any goal well within it (at most ~600 steps).
max_episode_steps: 1000
# Eval env horizon stored in the dataset (OGBench's pointmaze-giant limit).
eval_max_episode_steps: 1000
controller:
  kp: 10.0                 # D4RL p_gain
  kd: 1.0                  # D4RL d_gain = -1 (action = kp*(wp - pos) - kd*vel)
  action_noise_std: 0.5    # D4RL's noisy Maze2D datasets
  waypoint_tolerance: 0.5  # half a cell: always aim at the next cell's centre
  settle_steps: 200        # brake to rest on each goal: every segment starts at rest
seed: 0
num_workers: 2
relabel:
  - cost: costs/giant-asym.yaml
    dataset_id: qprl/pointmaze-giant-rest-asym-v0
  - cost: costs/giant-sym.yaml
    dataset_id: qprl/pointmaze-giant-rest-sym-v0
