# Symmetric twin traversal cost for PointMaze Medium (DESIGN.md section 3).
# Read by qprl_offline.costs.load_cost_model; keys are TerrainCostConfig's fields.
# The -asym and -sym files of one maze differ only in 'symmetric' and 'name':
# same terrain, same round-trip costs, but the symmetric one ignores direction.
type: terrain
name: medium-sym
maze_map: medium
symmetric: true
terrain:
  kind: hills
  # A high hill over the top-left room and a lower one right of centre, 2 units of
  # relief: long tasks climb and descend. Mean grade over free space ~0.38, max ~0.81:
  # grade_ref 0.45 keeps even the steepest descent above the min_rate floor.
  centers: [[-2.0, 2.0], [1.5, -1.0]]
  heights: [2.0, 1.0]
  widths: [1.5, 1.0]
# Per unit moved: 1 on the flat, 2 uphill and 0.5 downhill on a slope of grade_ref.
w_flat: 1.0
w_up: 2.0
w_down: 0.5
grade_ref: 0.45
min_rate: 0.1
time_cost: 0.001
# Cells inside the two 2-wide rooms, beside the busy cells (2,2) and (2,5): off the
# shortest routes but next to them, and never the only way through. [row, col]
hazard_cells: [[1, 2], [2, 6]]
hazard_boxes: []
hazard_penalty: 5.0
