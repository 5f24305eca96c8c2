# Asymmetric traversal cost for PointMaze Large (DESIGN.md section 3).
# Read by qprl_offline.costs.load_cost_model; keys are TerrainCostConfig's fields.
# The -asym and -sym files of one maze differ only in 'symmetric' and 'name':
# same terrain, same round-trip costs, but the symmetric one ignores direction.
type: terrain
name: large-asym
maze_map: large
symmetric: false
terrain:
  kind: hills
  # Three hills (top-left high, top-right, centre), 2 units of relief; the bottom row
  # is low ground. Mean grade over free space ~0.35.
  centers: [[-4.0, 2.5], [0.5, -1.0], [4.0, 2.0]]
  heights: [2.0, 1.0, 1.5]
  widths: [2.0, 1.2, 1.5]
# Per unit moved: 1 on the flat, 2 uphill and 0.5 downhill on a slope of grade_ref.
w_flat: 1.0
w_up: 2.0
w_down: 0.5
grade_ref: 0.35
min_rate: 0.1
time_cost: 0.001
# Loop cells beside busy junctions (3,4) and (5,8): avoidable detours, never the only
# corridor. [row, col]
hazard_cells: [[2, 4], [5, 9]]
hazard_boxes: []
hazard_penalty: 5.0
