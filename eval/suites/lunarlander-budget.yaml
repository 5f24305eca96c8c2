# Discrete LunarLander at the headline budget: QPRL, QRL and GCBC trained for 40,000 gradient
# steps instead of the paper-envs suite's 5,000 (where they land 70 / 73 / 77% of the task
# episodes against the paper's online 88.9% for QPRL), evaluated every 10,000 steps on the
# protocol's tasks (10 episodes per task each time: the eval/success learning curves), then on
# 20 per task at the end.
#   qprl bench --suite eval/suites/lunarlander-budget.yaml   (eval/results/lunarlander-budget/)
# Budget. 40,000 steps is what fits the 30 CPU-minutes a run may take: QPRL trains at ~21
# steps/s on one thread (paper-envs: 4.8 min for 5,000 steps), QRL at ~27, GCBC at ~360.
# Seeds 0 and 1 (each value-learner run costs 25-35 CPU-minutes). Stop it any time: it resumes.
name: lunarlander-budget
description: >-
  QPRL, QRL and GCBC on the discrete LunarLander (asymmetric fuel costs) at 40,000 gradient
  steps, with periodic evaluations every 10,000 steps.
seeds: [0, 1]
budget:
  max_steps: 40000
  batch_size: 256
  dataset_steps: 1000000
training:
  checkpoint_every: 1000
  periodic_eval_every: 10000
  periodic_eval_episodes: 10  # x 5 tasks = 50 episodes per point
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
methods:
  qprl: {label: QPRL, config: "trainers/qprl-{recipe}.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-{recipe}.yaml"}
  gcbc: {label: GCBC, config: "trainers/gcbc-{recipe}.yaml"}
tables:
  table1:
    kind: main
    title: "Discrete LunarLander (asymmetric costs) at 40,000 steps"
    methods: [qprl, qrl, gcbc]
    datasets: [lunarlander-discrete-asym]
    note: >-
      The paper's Table 1 (online): LunarLander QPRL 88.9% success (QRL 81.4). C* is the
      noise-free heuristic's cost in the same episode, a reference rather than a bound; that
      heuristic lands 92% of these task episodes.
  steps:
    kind: curve
    title: "Success during training, discrete LunarLander, every 10,000 steps"
    methods: [qprl, qrl, gcbc]
    datasets: [lunarlander-discrete-asym]
  table4:
    kind: paired
    title: "Cost / C* against QPRL on the episodes both solved, 40,000 steps"
    methods: [qprl, qrl, gcbc]
    datasets: [lunarlander-discrete-asym]
    reference: qprl
