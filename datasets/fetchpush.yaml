# FetchPush collected with the scripted pushing expert (qprl dataset build datasets/fetchpush.yaml).
# Keys are qprl_offline.data.recipes.FetchPushRecipe's fields; unknown keys are errors.
# The env_id (Fetch...) makes this a fetchpush recipe; 'family: fetchpush' says so explicitly.
# Relative paths are resolved against this file's folder first (then the repo root, then cwd).
family: fetchpush
dataset_id: qprl/fetchpush-v0
env_id: FetchPush-v4
# Offline Fetch datasets are a few hundred thousand steps; override with --steps.
# Collection speed, measured while a benchmark kept both of a 2-core machine's cores busy:
# 849 steps/s with 1 worker (--steps 5000 --workers 1), 550 steps/s with 2 workers
# (--steps 10000, process start-up included). So this size takes about 10-15 min to
# collect there, plus about 2 min to write (~4400 steps/s) and 2 min per relabelled copy.
total_steps: 500000
# Every episode is one env reset of this many steps (the env id's own horizon). The
# noise-free expert's first success comes after 16 steps on average, 26 at most (100 seeds).
max_episode_steps: 50
# Eval env horizon stored in the dataset; 0 = max_episode_steps.
eval_max_episode_steps: 0
controller:                    # qprl_offline.data.fetchpush_expert.FetchPushExpertConfig
  gain: 20.0                   # action per metre of error (1 / 0.05 m per step)
  push_gain: 6.0               # slower while pushing, so the object stops at the goal
  push_speed: 0.8              # cap on an action component while pushing
  approach_offset: 0.055       # line up this far behind the object's centre
  approach_height: 0.07        # travel this high above the object's centre
  push_height: -0.005          # push this low (the fingers touch the table at -0.008)
  push_overshoot: 0.03         # aim this far past the goal
  goal_tolerance: 0.02         # hold still once the object is this close to the goal
  position_tolerance: 0.015    # lower at the line-up point once this close to it
  line_tolerance: 0.02         # push while this close to the object-goal line
  clearance: 0.06              # rise first if the path passes this close to the object
  action_noise_std: 0.2        # Gaussian noise on (dx, dy, dz): 99% of episodes still succeed
  random_episode_fraction: 0.1 # episodes with uniform random actions, for coverage
seed: 0
num_workers: 2
relabel:
  - cost: costs/fetchpush-asym.yaml
    dataset_id: qprl/fetchpush-asym-v0
  - cost: costs/fetchpush-sym.yaml
    dataset_id: qprl/fetchpush-sym-v0
