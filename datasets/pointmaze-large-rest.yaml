# PointMaze Large collected as datasets/pointmaze-large.yaml, except that after each goal the
# expert brakes to rest on it before the next, so every goal segment starts at rest, as every
# evaluation episode does (qprl dataset build datasets/pointmaze-large-rest.yaml). The same
# option took QPRL + planner on Giant from 66 to 81% (eval/results/pointmaze-giant/).
# Keys are qprl_offline.data.recipes.Recipe's fields; unknown keys are errors.
# Relative paths are resolved against this file's folder first (then the repo root, then cwd).
dataset_id: qprl/pointmaze-large-rest-v0
env_id: PointMaze_Large-v3
maze_map: large
# D4RL Maze2D size; override with --steps (tests use a few thousand).
total_steps: 1000000
# Cap on one goal segment; the expert reaches any goal well within it.
max_episode_steps: 1000
# Eval env horizon stored in the dataset (Minari's D4RL PointMaze value for this map).
eval_max_episode_steps: 800
controller:
  kp: 10.0                 # D4RL p_gain
  kd: 1.0                  # D4RL d_gain = -1 (action = kp*(wp - pos) - kd*vel)
  action_noise_std: 0.5    # D4RL's noisy Maze2D datasets
  waypoint_tolerance: 0.5  # half a cell: always aim at the next cell's centre
  settle_steps: 200        # brake to rest on each goal: every segment starts at rest
seed: 0
num_workers: 2
relabel:
  - cost: costs/large-asym.yaml
    dataset_id: qprl/pointmaze-large-rest-asym-v0
  - cost: costs/large-sym.yaml
    dataset_id: qprl/pointmaze-large-rest-sym-v0
