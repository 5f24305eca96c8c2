# LunarLander-v3 with continuous actions [main, lateral], collected with gymnasium's
# heuristic lander plus Gaussian action noise (qprl dataset build
# datasets/lunarlander-continuous.yaml). Keys are
# qprl_offline.families.lunarlander.recipe.LunarLanderRecipe's fields; unknown keys are
# errors. Relative paths are resolved against this file's folder first.
family: lunarlander
dataset_id: qprl/lunarlander-continuous-v0
env_id: LunarLander-v3
continuous: true               # Box(2): main engine above 0, side engines beyond +-0.5
# D4RL-sized; override with --steps. Collection runs at ~15,000 steps/s on one core.
total_steps: 1000000
# One landing attempt per episode (it ends on coming to rest or on a crash); LunarLander's
# own limit. The noise-free heuristic needs 207 steps on average.
max_episode_steps: 1000
eval_max_episode_steps: 0      # 0 = max_episode_steps
controller:                    # qprl_offline.families.lunarlander.expert.LunarLanderExpertConfig
  epsilon: 0.05                # (discrete actions only)
  action_noise_std: 0.3        # Gaussian noise on [main, lateral]: 98% land on the pad
seed: 0
num_workers: 2
relabel:
  - cost: costs/lunarlander-asym.yaml
    dataset_id: qprl/lunarlander-continuous-asym-v0
  - cost: costs/lunarlander-sym.yaml
    dataset_id: qprl/lunarlander-continuous-sym-v0
