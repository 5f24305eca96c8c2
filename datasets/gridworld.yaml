# The Asymmetric GridWorld (the paper's Figure 4) collected the D4RL way
# (qprl dataset build datasets/gridworld.yaml). Keys are
# qprl_offline.families.gridworld.recipe.GridWorldRecipe's fields; unknown keys are errors.
# Relative paths are resolved against this file's folder first (then the repo root, then cwd).
family: gridworld
dataset_id: qprl/gridworld-v0
env_id: qprl/AsymGridWorld-v0
grid_map: asym20             # the shipped 20x20 map (qprl_offline/families/gridworld/geometry.py)
# 20x20 cells and four actions: 200,000 steps visit every (cell, action) pair many times over;
# override with --steps (tests use a few thousand).
total_steps: 200000
# Cap on one goal segment; the noisy expert takes 1.4x the shortest path on average (at most
# 3x in 20,000 steps; shortest paths are at most 88 moves here), so segments end at their goal.
max_episode_steps: 300
# Eval env horizon stored in the dataset (the env's registered limit).
eval_max_episode_steps: 400
controller:
  # Shortest paths in moves (unit cost: the expert knows neither terrain nor hazards), with a
  # uniformly random action instead of the planned one with this probability.
  epsilon: 0.25
seed: 0
num_workers: 2
relabel:
  - cost: costs/gridworld-asym.yaml
    dataset_id: qprl/gridworld-asym-v0
  - cost: costs/gridworld-asym-steep.yaml
    dataset_id: qprl/gridworld-asym-steep-v0
  - cost: costs/gridworld-sym.yaml
    dataset_id: qprl/gridworld-sym-v0
