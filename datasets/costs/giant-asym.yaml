# Asymmetric traversal cost for PointMaze Giant (OGBench's giant layout; DESIGN.md section 3).
# Read by qprl_offline.costs.load_cost_model; keys are TerrainCostConfig's fields.
# The -asym and -sym files of one maze differ only in 'symmetric' and 'name':
# same terrain, same round-trip costs, but the symmetric one ignores direction.
type: terrain
name: giant-asym
maze_map: giant
symmetric: false
terrain:
  kind: hills
  # Three hills (top-left high, top-right, bottom-centre), 2 units of relief; the bottom-left
  # and right-hand corridors are low ground. Each hill's steepest grade (0.61 height / width)
  # stays under the 0.63 at which the downhill rate would reach min_rate.
  centers: [[-5.0, 3.5], [4.5, 3.0], [0.0, -3.0]]
  heights: [2.0, 1.5, 1.5]
  widths: [2.0, 1.5, 1.5]
# Per unit moved: 1 on the flat, 2 uphill and 0.5 downhill on a slope of grade_ref.
w_flat: 1.0
w_up: 2.0
w_down: 0.5
grade_ref: 0.35
min_rate: 0.1
time_cost: 0.001
# Corridor cells on loops, each beside a junction: avoidable detours, never the only way
# (no task starts or ends in one). [row, col]
hazard_cells: [[1, 7], [5, 2], [9, 7]]
hazard_boxes: []
hazard_penalty: 5.0
