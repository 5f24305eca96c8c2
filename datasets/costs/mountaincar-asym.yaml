# The paper's asymmetric MountainCar cost (appendix B), for both MountainCar-v0 and
# MountainCarContinuous-v0: read by qprl_offline.families.registry.load_cost_model; keys are
# qprl_offline/families/mountaincar/costs.py HillEffortConfig's fields (its docstring has
# the formulas and the sizes). The -asym and -sym files differ only in 'symmetric' and 'name'.
type: hill_effort
name: mountaincar-asym
symmetric: false
# Per step at full force (a continuous force u in [-1, 1] is charged |u| times this; the
# discrete actions 0/1/2 are u = -1/0/+1): 1 when the force points the way the track
# rises at the car's position (slope 3 cos(3 x)), 0.1 when it points downhill.
w_up: 1.0
w_down: 0.1
# Every step, coasting included: 200 steps of standing still cost 2.
time_cost: 0.01
# Cost per unit of height h = sin(3 x) gained: the exactly conservative part, off here
# (the appendix charges the force, not the climb).
w_climb: 0.0
position_dims: [0]
