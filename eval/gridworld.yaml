# Evaluation protocol for the Asymmetric GridWorld (DESIGN.md section 6), read by
# qprl_offline.families.protocols.load_protocol. Tasks are [row, col] cells (row 0 at the
# top) of the asym20 map; the agent must stand in the goal cell. C* is exact (Dijkstra on
# the grid graph) under datasets/costs/gridworld-asym.yaml, with the reverse task's C*, the
# appendix's steep variant (gridworld-asym-steep.yaml) and the symmetric twin
# (gridworld-sym.yaml) beside it, and the shortest path in moves.
name: gridworld
family: gridworld
env_id: qprl/AsymGridWorld-v0
grid_map: asym20
tasks:
  # The headline task (the paper's): bottom-left corner up the switchback to the top-right
  # one. 68 moves; C* 87 (reverse 58.5), steep 144, symmetric 72.75.
  - {name: climb-corner, start: [19, 0], goal: [0, 19]}
  # Its reverse, all downhill: 68 moves; C* 58.5 (reverse 87), steep 68, symmetric 72.75.
  - {name: descend-corner, start: [0, 19], goal: [19, 0]}
  # The other diagonal, climbing: 66 moves; C* 85 (reverse 56.5), steep 142, symmetric 70.75.
  - {name: climb-other-corner, start: [19, 19], goal: [0, 0]}
  # ... and descending: 66 moves; C* 56.5 (reverse 85), steep 66, symmetric 70.75.
  - {name: descend-other-corner, start: [0, 0], goal: [19, 19]}
  # Across the third band (no net climb) round the wall of row 12 into the side room:
  # 23 moves; C* 24 both ways, steep 31, symmetric 24.
  - {name: traverse-band, start: [13, 19], goal: [13, 0]}
  # A short climb across the top band: 23 moves; C* 27 (reverse 21), steep 39, symmetric 24.
  - {name: summit-climb, start: [4, 0], goal: [0, 19]}
episodes_per_task: 10
max_episode_steps: 400        # the env's registered limit
seed: 10000                   # training seeds are small integers; eval seeds start here
success_threshold: 0.5        # in cells: the goal cell itself
random_goals: 20              # episodes of the random-goals mode (free-cell pairs)
success_bonus: 200.0          # about 2.3x the largest task C* (87), 1.4x the steep one (144)
lyapunov_eps: 0.0
diagnostic_pairs: 512
