# Evaluation protocol for MountainCarContinuous-v0 (Box(1) forces), read by
# qprl_offline.families.protocols.load_protocol; the family is
# qprl_offline/families/mountaincar. A task starts the car at rest at a position (start)
# and asks it to pass within success_threshold of a target position (goal); the valley
# bottom is x = -pi/6 = -0.5236, the right crest pi/6 = 0.5236. There is no exact oracle:
# C* is the cost of the noise-free energy-pumping expert on the same start and target, the
# cheaper of its two ways (pushing along all the motion, or on descents only: about a fifth
# of the cost under the asymmetric model), a reference, not a lower bound. Costs:
# datasets/costs/mountaincar-{asym,sym}.yaml.
name: mountaincar-continuous
family: mountaincar
env_id: MountainCarContinuous-v0
tasks:
  # The classic task: the flag target 0.5 is the env's goal_position 0.45 plus the radius,
  # so its window [0.45, 0.55], entered from the left below 0.52, is the env's own x >= 0.45.
  - {name: flag, start: [-0.5236], goal: [0.5]}
  - {name: left-hill, start: [-0.5236], goal: [-1.0]}    # up the left hill instead
  - {name: mid-right, start: [-0.5236], goal: [0.2]}     # partway up the right hill
  - {name: reverse, start: [0.45], goal: [-0.5236]}      # from the flag back down: coasting
  - {name: left-to-flag, start: [-1.0], goal: [0.5]}     # from the left hill over to the flag
episodes_per_task: 10
max_episode_steps: 400         # the slower expert (descents only) needs up to 266
seed: 10000                    # training seeds are small integers; eval seeds start here
success_threshold: 0.05        # the family's goal radius (a car moves at most 0.07 a step)
start_noise: 0.02              # each episode moves the start by up to 0.02 (seeded)
random_goals: 20               # starts at rest in [-1.2, 0.5], targets in [-1.15, 0.55]
success_bonus: 100.0           # 2x the dearest arrival: pumping along the motion to the flag, 47
lyapunov_eps: 0.0
diagnostic_pairs: 64
