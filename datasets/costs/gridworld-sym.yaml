# Symmetric twin of gridworld-asym.yaml (DESIGN.md section 3): the same terrain, hazards and
# round-trip costs, but a move costs the same both ways: 1 along a row, 1.25 up or down a
# row (k_sym = (k_up - k_down) / 2 = 0.25 per unit of height), and a hazard 2.5 on the way
# in and 2.5 on the way out. gridworld-asym.yaml = this + the potential 0.75 * h + 2.5 *
# [hazard], so both have the same cheapest routes. Keys are GridCostConfig's fields.
type: grid_terrain
name: gridworld-sym
grid_map: asym20
symmetric: true
terrain:
  # h = 19 - row: one unit up per row towards the top edge, flat along a row. The goal
  # corner [0, 19] lies 19 units above the start corner [19, 0].
  kind: slope
  rise_per_row: 1.0
  rise_per_col: 0.0
# The asymmetric rates the twin is made from (1 along a row, 2 up, 0.5 down per unit of height).
w_flat: 1.0
w_up: 2.0
w_down: 0.5
grade_ref: 1.0
min_rate: 0.1        # never binds on this slope (a move changes h by 1 unit at most)
time_cost: 0.125     # a step that does not move (a bump into a wall or the edge)
# Four hazard cells beside the main corridors, each one step off a much-used cell: the noisy
# expert's random actions step into them now and then, and no eval task's cheapest route
# enters one (tests/test_gridworld.py checks both).
hazard_cells:
  - [3, 18]    # beside the climb to the goal corner (column 17)
  - [7, 4]     # beside the corner of the left-hand climb (column 3 into row 6)
  - [12, 19]   # beside the right-hand door of row 12
  - [17, 17]   # beside the bottom corridor's turn into the first gap (row 16 to column 16)
hazard_penalty: 5.0
