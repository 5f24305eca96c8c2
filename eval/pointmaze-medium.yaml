# Evaluation protocol for PointMaze Medium (DESIGN.md section 6), read by
# qprl_offline.families.protocols.load_protocol. Tasks are [row, col] cells (row 0 at the
# top); the env adds its uniform +-0.25 position noise to both ends. They were chosen
# against datasets/costs/medium-asym.yaml (a high hill over the top-left room, a lower one
# right of centre): C* asym / reverse from the oracle, cell centre to cell centre.
name: pointmaze-medium
env_id: PointMaze_Medium-v3
maze: medium
tasks:
  - {name: task1-up, start: [6, 5], goal: [1, 1]}     # 11 cells, climbs the big hill: C* 11.9 (rev 7.1)
  - {name: task2-down, start: [1, 1], goal: [6, 5]}   # the reverse: C* 7.1 (rev 11.9)
  - {name: task3-level, start: [6, 1], goal: [1, 6]}  # corner to corner, up and down: C* 8.5 both ways
  - {name: task4-up, start: [6, 6], goal: [2, 2]}     # C* 10.3 (rev 4.9)
  - {name: task5-down, start: [2, 1], goal: [5, 6]}   # C* 5.1 (rev 9.3)
episodes_per_task: 10
max_episode_steps: 600        # gymnasium-robotics' own limit for PointMaze_Medium-v3
seed: 20000
success_threshold: 0.45
random_goals: 20
success_bonus: 30.0           # about 2.5x the largest task C*
lyapunov_eps: 0.0
diagnostic_pairs: 512
oracle_resolution: 9
