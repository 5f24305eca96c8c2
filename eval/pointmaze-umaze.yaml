# Evaluation protocol for PointMaze UMaze (DESIGN.md section 6), read by
# qprl_offline.families.protocols.load_protocol. Tasks are [row, col] cells (row 0 at the
# top); the env adds its uniform +-0.25 position noise to both ends. They were chosen
# against datasets/costs/umaze-asym.yaml (a ramp rising to the top-right cell [1, 3]):
# C* asym / reverse / symmetric twin from the oracle, cell centre to cell centre.
name: pointmaze-umaze
env_id: PointMaze_UMaze-v3
maze: umaze
tasks:
  - {name: task1-down, start: [1, 1], goal: [3, 1]}   # whole U, net descent: C* 4.6 (rev 7.6)
  - {name: task2-up, start: [3, 1], goal: [1, 1]}     # whole U, net climb: C* 7.6 (rev 4.6)
  - {name: task3-climb, start: [3, 1], goal: [1, 3]}  # bottom to top: C* 7.6 (rev 1.6)
  - {name: task4-descend, start: [1, 3], goal: [3, 1]}  # top to bottom: C* 1.6 (rev 7.6)
  - {name: task5-ridge, start: [3, 3], goal: [1, 1]}  # over the high corner and down: C* 4.2
episodes_per_task: 10
max_episode_steps: 300        # gymnasium-robotics' own limit for PointMaze_UMaze-v3
seed: 10000                   # training seeds are small integers; eval seeds start here
success_threshold: 0.45       # the env's goal radius
random_goals: 20              # episodes of the random-goals mode
success_bonus: 20.0           # about 2.5x the largest task C*
lyapunov_eps: 0.0
diagnostic_pairs: 512
oracle_resolution: 9
