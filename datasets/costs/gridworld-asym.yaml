# Asymmetric traversal cost of the Asymmetric GridWorld (the paper's Figure 4; DESIGN.md
# section 3). Read by qprl_offline.families.registry.load_cost_model; keys are
# qprl_offline.families.gridworld.costs.GridCostConfig's fields. gridworld-sym.yaml is its
# symmetric twin (same terrain and hazards, same round-trip costs, no direction);
# gridworld-asym-steep.yaml the appendix's 5 / 1 variant.
type: grid_terrain
name: gridworld-asym
grid_map: asym20
symmetric: false
terrain:
  # h = 19 - row: one unit up per row towards the top edge, flat along a row. The goal
  # corner [0, 19] lies 19 units above the start corner [19, 0].
  kind: slope
  rise_per_row: 1.0
  rise_per_col: 0.0
# Per move: 1 along a row, 2 up a row, 0.5 down a row (one unit of height = grade_ref).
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
