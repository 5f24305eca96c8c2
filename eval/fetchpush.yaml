# Evaluation protocol for FetchPush-v4 (DESIGN.md section 6), read by
# qprl_offline.families.protocols.load_protocol. A task places the object (start) and the
# goal at table positions [x, y]; FetchPush samples both within 0.15 m of the gripper's start
# (1.363, 0.749), so every task lies in x 1.213..1.513, y 0.599..0.899. They were chosen
# against datasets/costs/fetchpush-asym.yaml: the incline rises along +x, and a hazard strip
# lies at x 1.263..1.463, y 0.825..0.870. C* is the cost of the noise-free scripted expert on
# the same push (there is no planner for pushing): a reference, not a lower bound.
name: fetchpush
family: fetchpush
env_id: FetchPush-v4
tasks:
  - {name: task1-uphill, start: [1.25, 0.70], goal: [1.45, 0.70]}     # 0.2 m straight up +x
  - {name: task2-downhill, start: [1.47, 0.70], goal: [1.27, 0.70]}   # the reverse push, down
  - {name: task3-across, start: [1.36, 0.62], goal: [1.36, 0.80]}     # along the contour, +y
  - {name: task4-hazard, start: [1.30, 0.89], goal: [1.32, 0.66]}     # straight line crosses the strip
  - {name: task5-diagonal, start: [1.27, 0.64], goal: [1.47, 0.80]}   # up and across
episodes_per_task: 10
max_episode_steps: 50          # FetchPush-v4's own limit
seed: 10000                    # training seeds are small integers; eval seeds start here
success_threshold: 0.05        # the env's distance_threshold
position_noise: 0.02           # each episode moves object and goal by up to 2 cm (seeded)
random_goals: 20               # object and goal drawn as FetchPush draws them
success_bonus: 1.0             # about 2x the costliest task's C*
lyapunov_eps: 0.0
diagnostic_pairs: 48
