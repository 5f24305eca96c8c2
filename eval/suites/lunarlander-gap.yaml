# The asymmetric gap on LunarLander: QPRL and QRL trained on the discrete lander's asymmetric
# fuel costs (main engine 3 per unit, side engines 1) and on its symmetric twin (both at 2),
# the paper-envs suite's budget (5,000 steps at batch 256), seeds 0-1.
#   qprl bench --suite eval/suites/lunarlander-gap.yaml   (eval/results/lunarlander-gap/)
# Budget. QPRL trains at ~20 steps/s on one thread beside another run (about 5 minutes),
# QRL at ~27 (about 3.5); each evaluation lands 100 task episodes.
name: lunarlander-gap
description: >-
  QPRL and QRL on the discrete LunarLander under the asymmetric and the symmetric fuel cost,
  at 5,000 gradient steps: the asymmetric gap.
seeds: [0, 1]
budget:
  max_steps: 5000
  batch_size: 256
  dataset_steps: 1000000
training:
  checkpoint_every: 1000
  periodic_eval_every: 0
evaluation:
  episodes_per_task: 20       # x 5 tasks = 100 episodes per run
  random_goals: 0
  figures: false
datasets:
  lunarlander-discrete-asym:
    recipe: datasets/lunarlander.yaml
    dataset_id: qprl/lunarlander-asym-v0
    protocol: eval/lunarlander.yaml
    label: LunarLander (discrete)
  lunarlander-discrete-sym:
    recipe: datasets/lunarlander.yaml
    dataset_id: qprl/lunarlander-sym-v0
    protocol: eval/lunarlander.yaml
    label: LunarLander (discrete, sym)
methods:
  qprl: {label: QPRL, config: "trainers/qprl-{recipe}.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-{recipe}.yaml"}
tables:
  table1:
    kind: main
    title: "Discrete LunarLander under the symmetric and the asymmetric fuel cost (5,000 steps)"
    methods: [qprl, qrl]
    datasets: [lunarlander-discrete-sym, lunarlander-discrete-asym]
    note: >-
      Each column's C* is the noise-free heuristic lander's cost on the same episode under
      that column's cost.
  table2:
    kind: gap
    title: "LunarLander: symmetric vs asymmetric costs"
    methods: [qprl, qrl]
    pairs:
      - {symmetric: lunarlander-discrete-sym, asymmetric: lunarlander-discrete-asym,
         label: LunarLander (discrete)}
