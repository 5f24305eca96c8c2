# Evaluation protocol for PointMaze Large (DESIGN.md section 6), read by
# qprl_offline.families.protocols.load_protocol. Tasks are [row, col] cells (row 0 at the
# top); the env adds its uniform +-0.25 position noise to both ends. They were chosen
# against datasets/costs/large-asym.yaml (three hills, low ground along the bottom row):
# C* asym / reverse from the oracle, cell centre to cell centre.
name: pointmaze-large
env_id: PointMaze_Large-v3
maze: large
tasks:
  - {name: task1-up, start: [7, 1], goal: [3, 10]}    # 19 cells: C* 19.7 (rev 15.0)
  - {name: task2-down, start: [3, 10], goal: [7, 1]}  # the reverse: C* 15.0 (rev 19.7)
  - {name: task3-level, start: [7, 1], goal: [7, 10]}  # along the bottom, 19 cells: C* 17.3 (rev 17.5)
  - {name: task4-down, start: [1, 10], goal: [7, 2]}  # C* 13.8 (rev 18.5)
  - {name: task5-up, start: [7, 9], goal: [1, 1]}     # up to the high top-left: C* 17.7 (rev 9.7)
episodes_per_task: 10
max_episode_steps: 800        # gymnasium-robotics' own limit for PointMaze_Large-v3
seed: 30000
success_threshold: 0.45
random_goals: 20
success_bonus: 50.0           # about 2.5x the largest task C*
lyapunov_eps: 0.0
diagnostic_pairs: 512
oracle_resolution: 9
