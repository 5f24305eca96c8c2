# Evaluation protocol for PointMaze Giant (OGBench's giant layout; DESIGN.md section 6), read
# by qprl_offline.families.protocols.load_protocol. The tasks are OGBench's five
# pointmaze-giant-navigate tasks, [row, col] cells (row 0 at the top); the env adds its
# uniform +-0.25 position noise to both ends. C* asym / reverse from the oracle against
# datasets/costs/giant-asym.yaml (three hills, low ground along the bottom-left and the right),
# cell centre to cell centre. The noise-free expert (qprl eval expert --cost
# datasets/costs/giant-asym.yaml --protocol eval/pointmaze-giant.yaml) solves every task in
# 334-588 steps, at cost / C* 1.29 and 0.40 hazard entries per episode (task1's cell path
# passes two hazards).
name: pointmaze-giant
env_id: PointMaze_Large-v3     # gymnasium-robotics' Large env with the giant maze_map
maze: giant
tasks:
  - {name: task1-across, start: [1, 1], goal: [10, 14]}   # top-left to bottom-right: C* 24.0 (rev 29.7)
  - {name: task2-across, start: [1, 14], goal: [10, 1]}   # top-right to bottom-left: C* 22.6 (rev 24.2)
  - {name: task3-up, start: [8, 14], goal: [1, 1]}        # up to the high top-left: C* 27.7 (rev 22.0)
  - {name: task4-level, start: [8, 3], goal: [5, 12]}     # C* 22.5 (rev 21.0)
  - {name: task5-near, start: [5, 9], goal: [3, 8]}       # near, round a wall: C* 15.7 (rev 15.9)
episodes_per_task: 10
max_episode_steps: 1000       # OGBench's pointmaze-giant limit
seed: 40000
success_threshold: 0.45
random_goals: 20
success_bonus: 70.0           # about 2.5x the largest task C*
lyapunov_eps: 0.0
diagnostic_pairs: 512
oracle_resolution: 9
