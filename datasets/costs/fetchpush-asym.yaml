# Asymmetric pushing cost for FetchPush-v4 (DESIGN.md section 3).
# Read by qprl_offline.costs.load_cost_model; keys are InclineCostConfig's fields
# (qprl_offline/incline_costs.py, whose docstring explains the units).
# The -asym and -sym files differ only in 'symmetric' and 'name':
# same incline, same round-trip costs, but the symmetric one ignores direction.
type: incline
name: fetchpush-asym
symmetric: false
# A virtual incline on the table rising along +x, away from the robot. Object and goal
# (x, y) are sampled within 0.15 m of the start (1.363, 0.749), a 0.3 m square; at
# grade = grade_ref the object's move costs exactly w_up per metre pushed straight
# uphill and w_down straight downhill, so crossing the square costs 0.6 up, 0.15 down.
uphill: [1.0, 0.0]
grade: 0.25
origin: [1.363, 0.749]
# Observation dims: object (x, y) and the gripper position whose motion costs energy.
position_dims: [3, 4]
effort_dims: [0, 1, 2]
# Per metre the object moves: 1 across the slope, 2 uphill and 0.5 downhill.
w_flat: 1.0
w_up: 2.0
w_down: 0.5
grade_ref: 0.25
min_rate: 0.1
# The scripted expert's push (16 steps to the goal) moves the object ~0.15 m and the
# gripper ~0.5 m: the object's move is ~60 % of its cost, gripper energy ~20 %, time the
# rest (incline_costs.py's docstring has the numbers).
w_effort: 0.1
time_cost: 0.003
# [xmin, xmax, ymin, ymax] in world (x, y): a 0.045 m strip on the robot's left (+y)
# side of the sampled square, 0.2 m long with 0.05 m gaps at both ends to go round it.
# A fifth of straight start-to-goal pushes pass through it, a tenth start in it and a
# tenth end in it (the noise-free expert enters it in a quarter of its episodes). Each step
# that takes the object into it is one violation.
hazard_boxes:
  - [1.263, 1.463, 0.825, 0.870]
hazard_penalty: 0.5
