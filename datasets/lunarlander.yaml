# LunarLander-v3 with discrete actions, collected with gymnasium's heuristic lander plus
# epsilon-random actions (qprl dataset build datasets/lunarlander.yaml). Keys are
# qprl_offline.families.lunarlander.recipe.LunarLanderRecipe's fields; unknown keys are
# errors. Relative paths are resolved against this file's folder first.
family: lunarlander
dataset_id: qprl/lunarlander-v0
env_id: LunarLander-v3
continuous: false              # the 4 discrete actions: nothing, left, main, right engine
# D4RL-sized; override with --steps. Collection runs at ~20,000 steps/s on one core.
total_steps: 1000000
# One landing attempt per episode (it ends on coming to rest or on a crash); LunarLander's
# own limit. The noise-free heuristic needs 253 steps on average.
max_episode_steps: 1000
eval_max_episode_steps: 0      # 0 = max_episode_steps
controller:                    # qprl_offline.families.lunarlander.expert.LunarLanderExpertConfig
  epsilon: 0.05                # a random action 5% of the time: 74% land on the pad, 16% crash
  action_noise_std: 0.3        # (continuous actions only)
seed: 0
num_workers: 2
relabel:
  - cost: costs/lunarlander-asym.yaml
    dataset_id: qprl/lunarlander-asym-v0
  - cost: costs/lunarlander-sym.yaml
    dataset_id: qprl/lunarlander-sym-v0
