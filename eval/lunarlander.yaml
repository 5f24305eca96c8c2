# Evaluation protocol for LunarLander-v3 with discrete actions (DESIGN.md section 6), read by
# qprl_offline.families.protocols.load_protocol. LunarLander has one pad, at (0, 0) in state
# units, so every goal is the pad and the tasks differ by their start: the initial push
# [fx, fy] on the lander, in units of the env's INITIAL_RANDOM (1000 N; +x right, +y up).
# Each episode adds push_noise times the env's own random push and takes its terrain from
# its seed. Success = at rest on both legs within success_threshold of the pad's centre.
# C* is the noise-free heuristic's cost in the same episode (there is no planner for
# landing): a reference, not a lower bound. Measured (qprl eval expert --cost
# datasets/costs/lunarlander-asym.yaml --protocol eval/lunarlander.yaml): mean C* 257
# (drop), 557 (left: 9 of 10 land, two after hovering ~1000 cost), 353 (right: 8 land), 266
# (down), 325 (up-right: 9 land); 92% of the task episodes and 85% of the random ones land.
name: lunarlander
family: lunarlander
env_id: LunarLander-v3
continuous: false              # the 4 discrete actions
tasks:
  - {name: task1-drop, start: [0.0, 0.0], goal: [0.0, 0.0]}          # no push: straight down
  - {name: task2-push-left, start: [-1.0, 0.0], goal: [0.0, 0.0]}    # fly back from the left
  - {name: task3-push-right, start: [1.0, 0.0], goal: [0.0, 0.0]}    # ... and from the right
  - {name: task4-push-down, start: [0.0, -1.0], goal: [0.0, 0.0]}    # brake a fast fall
  - {name: task5-push-up-right, start: [0.7, 0.7], goal: [0.0, 0.0]} # up and away
episodes_per_task: 10
max_episode_steps: 1000        # LunarLander-v3's own limit
seed: 10000                    # training seeds are drawn from the recipe's seed; eval seeds start here
success_threshold: 0.2         # the pad's half width: the lander's centre over the pad
push_noise: 0.1                # each episode adds 0.1 x the env's own push draw (seeded)
random_goals: 20               # pushes drawn as LunarLander draws them
success_bonus: 1000.0          # about 2x the costliest task's mean C*: a crash (~-105) scores below a landing
lyapunov_eps: 0.0
diagnostic_pairs: 0            # no ground-truth distances to rank against
