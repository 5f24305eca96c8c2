# Asymmetric fuel cost for LunarLander-v3, both action spaces (DESIGN.md section 3; the
# paper's appendix B). Read by qprl_offline.families.registry.load_cost_model; keys are
# FuelCostConfig's fields (qprl_offline/families/lunarlander/costs.py, whose docstring
# explains the formula and the units). The -asym and -sym files differ only in 'symmetric'
# and 'name': same time cost and crash penalty, but the symmetric one prices both engines
# at the mean, 2 per unit.
type: fuel
name: lunarlander-asym
symmetric: false
# Per unit of fuel (one step of an engine at full power; a continuous throttle burns 0.5-1
# units per step, by the env's own throttle law): upward thrust 3, lateral thrust 1.
w_main: 3.0
w_side: 1.0
# Every step, so standing still is never free: ~10 over a 207-step heuristic landing, whose
# fuel costs ~284 here (continuous; 311 discrete).
time_cost: 0.05
# The step that crashes (game over or off the screen): one violation. The paper's -100.
crash_penalty: 100.0
