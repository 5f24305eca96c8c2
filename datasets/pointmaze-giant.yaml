# PointMaze Giant (OGBench's giant layout, 12 x 16 cells) collected the D4RL Maze2D way
# (qprl dataset build datasets/pointmaze-giant.yaml). gymnasium-robotics has no Giant env: the
# dataset's env is the Large one with this maze_map, which its env spec records.
# Keys are qprl_offline.data.recipes.Recipe's fields; unknown keys are errors.
# Relative paths are resolved against this file's folder first (then the repo root, then cwd).
dataset_id: qprl/pointmaze-giant-v0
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
seed: 0
num_workers: 2
relabel:
  - cost: costs/giant-asym.yaml
    dataset_id: qprl/pointmaze-giant-asym-v0
  - cost: costs/giant-sym.yaml
    dataset_id: qprl/pointmaze-giant-sym-v0
