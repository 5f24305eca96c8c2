# PointMaze (umaze) collected the D4RL Maze2D way (qprl dataset build datasets/pointmaze-umaze.yaml).
# Keys are qprl_offline.data.recipes.Recipe's fields; unknown keys are errors.
# Relative paths are resolved against this file's folder first (then the repo root, then cwd).
dataset_id: qprl/pointmaze-umaze-v0
env_id: PointMaze_UMaze-v3
maze_map: umaze
# D4RL Maze2D size; override with --steps (tests use a few thousand).
total_steps: 1000000
# Cap on one goal segment; the expert reaches any goal well within it.
max_episode_steps: 1000
# Eval env horizon stored in the dataset (Minari's D4RL PointMaze value for this map).
eval_max_episode_steps: 300
controller:
  kp: 10.0                 # D4RL p_gain
  kd: 1.0                  # D4RL d_gain = -1 (action = kp*(wp - pos) - kd*vel)
  action_noise_std: 0.5    # D4RL's noisy Maze2D datasets
  waypoint_tolerance: 0.5  # half a cell: always aim at the next cell's centre
seed: 0
num_workers: 2
relabel:
  - cost: costs/umaze-asym.yaml
    dataset_id: qprl/pointmaze-umaze-asym-v0
  - cost: costs/umaze-sym.yaml
    dataset_id: qprl/pointmaze-umaze-sym-v0
