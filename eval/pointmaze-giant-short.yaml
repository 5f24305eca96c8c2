# Short PointMaze Giant tasks from rest (read by qprl_offline.families.protocols.load_protocol):
# one or two cells up into the corners the long tasks end in, and back down. Every episode
# starts at rest, while the data passes these cells at the expert's top speed, so a controller
# that reads its direction from the velocity stalls here (scripts/start_from_rest.py probes its
# actions). The noise-free expert solves every task:
#   qprl eval expert --cost datasets/costs/giant-asym.yaml --protocol eval/pointmaze-giant-short.yaml
name: pointmaze-giant-short
env_id: PointMaze_Large-v3     # gymnasium-robotics' Large env with the giant maze_map
maze: giant
tasks:
  - {name: up-4-12, start: [4, 12], goal: [3, 12]}     # one cell up the top-right hill
  - {name: up-3-1, start: [3, 1], goal: [1, 1]}        # two cells up into the top-left corner
  - {name: up-2-1, start: [2, 1], goal: [1, 1]}        # one cell up into the top-left corner
  - {name: down-1-1, start: [1, 1], goal: [3, 1]}      # the same two cells, down
episodes_per_task: 10
max_episode_steps: 300
seed: 41000
success_threshold: 0.45
random_goals: 0
success_bonus: 70.0
lyapunov_eps: 0.0
diagnostic_pairs: 512
oracle_resolution: 9
