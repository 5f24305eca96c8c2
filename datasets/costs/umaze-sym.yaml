# Symmetric twin traversal cost for PointMaze UMaze (DESIGN.md section 3).
# Read by qprl_offline.costs.load_cost_model; keys are TerrainCostConfig's fields.
# The -asym and -sym files of one maze differ only in 'symmetric' and 'name':
# same terrain, same round-trip costs, but the symmetric one ignores direction.
type: terrain
name: umaze-sym
maze_map: umaze
symmetric: true
terrain:
  kind: ramp
  # Rises from the bottom-left free cell towards the top-right one: 1.5 units over the
  # maze, grade 0.25 along either axis, so corridor moves run at exactly w_up / w_down.
  start: [-1.5, -1.5]
  end: [1.5, 1.5]
  height: 1.5
# Per unit moved: 1 on the flat, 2 uphill and 0.5 downhill on a slope of grade_ref.
w_flat: 1.0
w_up: 2.0
w_down: 0.5
grade_ref: 0.25
min_rate: 0.1
time_cost: 0.001
# UMaze has a single corridor, so whole hazard cells would block it. Instead two strips
# run along the outer wall of the top corridor's middle cell (1, 2) and of the right-hand
# connector (2, 3): a ball that drifts wide enters them (the noisy expert about once per
# 400 steps); the cheapest paths, and every eval task's end cells, stay clear of them.
# [xmin, xmax, ymin, ymax]; the ball's centre reaches 0.1 short of a wall.
hazard_cells: []
hazard_boxes:
  - [-0.5, 0.5, 1.2, 1.5]
  - [1.2, 1.5, -0.5, 0.5]
hazard_penalty: 5.0
