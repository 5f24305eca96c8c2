# The paper's appendix B variant of the Asymmetric GridWorld cost: a move up a row costs 5,
# a move down a row 1 (and along a row 1, which the appendix leaves open; the same as the
# Figure 4 variant). Otherwise gridworld-asym.yaml: the same map, slope and hazards. Its
# symmetric twin would charge 3 per move up or down (k_sym = 2). Keys are GridCostConfig's
# fields.
type: grid_terrain
name: gridworld-asym-steep
grid_map: asym20
symmetric: false
terrain:
  # h = 19 - row: one unit up per row towards the top edge, flat along a row. The goal
  # corner [0, 19] lies 19 units above the start corner [19, 0].
  kind: slope
  rise_per_row: 1.0
  rise_per_col: 0.0
# Per move: 1 along a row, 5 up a row, 1 down a row (one unit of height = grade_ref).
w_flat: 1.0
w_up: 5.0
w_down: 1.0
grade_ref: 1.0
min_rate: 0.1        # never binds: w_down = w_flat, so descents are never discounted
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
