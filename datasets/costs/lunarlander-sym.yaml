# Symmetric twin of datasets/costs/lunarlander-asym.yaml (DESIGN.md section 3; the paper's
# appendix B). Read by qprl_offline.families.registry.load_cost_model; keys are
# FuelCostConfig's fields (qprl_offline/families/lunarlander/costs.py, whose docstring
# explains the formula and the units). The -asym and -sym files differ only in 'symmetric'
# and 'name': same time cost and crash penalty, but the symmetric one prices both engines
# at the mean, 2 per unit.
type: fuel
name: lunarlander-sym
symmetric: true
# With symmetric: true both engines cost the mean of these, 2 per unit of fuel: the
# asymmetric model is this one plus 1 per unit of upward and -1 per unit of lateral thrust
# (not a potential: hovering in place burns main-engine fuel round a closed path).
w_main: 3.0
w_side: 1.0
# Every step, so standing still is never free: ~10 over a 207-step heuristic landing, whose
# fuel costs ~212 here (continuous; 241 discrete; 284 and 311 under the asymmetric model).
time_cost: 0.05
# The step that crashes (game over or off the screen): one violation. The paper's -100.
crash_penalty: 100.0
