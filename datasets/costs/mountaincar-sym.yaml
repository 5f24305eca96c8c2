# The symmetric twin of mountaincar-asym.yaml (qprl_offline/families/mountaincar/costs.py):
# every push costs (w_up + w_down) / 2 = 0.55 per step at full force, whichever way it
# points, so a policy that pushes uphill and downhill equally often pays what it pays under
# the asymmetric cost. The effort's asymmetry is not a potential (costs.py's docstring says
# why), so the two models do not share their optimal policies.
type: hill_effort
name: mountaincar-sym
symmetric: true
w_up: 1.0
w_down: 0.1
time_cost: 0.01
w_climb: 0.0
position_dims: [0]
