# MountainCar-v0 (Discrete(3) actions) collected with the noisy energy-pumping expert
# (qprl dataset build datasets/mountaincar.yaml). Keys are
# qprl_offline/families/mountaincar/recipe.py MountainCarRecipe's fields; unknown keys are
# errors. Observations are goal dicts (observation [position, velocity], achieved_goal
# [position], desired_goal [target]); actions are stored as the env's int64 indices.
family: mountaincar
dataset_id: qprl/mountaincar-v0
env_id: MountainCar-v0
# Measured at 40,000 steps: 873 goal segments, 46 steps on average, 872 reach their
# target. Collection runs at 10,000-15,000 steps/s per worker; override the size with --steps.
total_steps: 200000
# Longest goal segment; at 40,000 steps the longest that arrived took 399 (pumping on
# descents only is the slow way).
max_episode_steps: 400
# Eval env horizon stored in the dataset; 0 = max_episode_steps.
eval_max_episode_steps: 0
controller:                    # qprl_offline/families/mountaincar/expert.py MountainCarExpertConfig
  energy_margin: 0.05          # coast once the energy exceeds the target's need by 0.05 h
  random_action_prob: 0.2      # D4RL epsilon: a uniformly random action
  action_noise_std: 0.5        # Gaussian force noise (continuous env only)
  descent_only_fraction: 0.5   # segments that push only on descents (the cheap way, asymmetric)
seed: 0
num_workers: 2
relabel:
  - cost: costs/mountaincar-asym.yaml
    dataset_id: qprl/mountaincar-asym-v0
  - cost: costs/mountaincar-sym.yaml
    dataset_id: qprl/mountaincar-sym-v0
