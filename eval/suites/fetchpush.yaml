# The comparison on FetchPush-v4 (issue "FetchPush"; DESIGN.md sections 3 and 5), under the
# same budget as eval/suites/pointmaze.yaml:
#   qprl bench --suite eval/suites/fetchpush.yaml            (writes eval/results/fetchpush/)
#   qprl bench --suite eval/suites/fetchpush.yaml --only s0  (one seed first)
# Table 1: every method on the asymmetric push costs (a virtual incline along +x, gripper
# energy, a hazard strip). Table 2: symmetric vs asymmetric success for QPRL, QRL, DDPG+HER.
# 27 runs = (6 methods + 3 methods on the symmetric twin) x 3 seeds, seed by seed.
# The dataset: 500,000 steps of the scripted push expert (datasets/fetchpush.yaml: 50-step
# episodes, action noise 0.2, 10% random-action episodes), relabelled twice.
# C* on FetchPush is the noise-free expert's cost on the same push (no planner exists), so
# cost / C* below 1 is possible; see eval/fetchpush.yaml.
# Keys: qprl_offline/bench/suite.py (unknown keys are errors).
name: fetchpush
description: >-
  QPRL against QRL, Contrastive RL, DDPG+HER, SAC+HER and GCBC on FetchPush-v4 data from a
  scripted noisy push expert, relabelled with an asymmetric incline cost and a hazard strip,
  plus the symmetric twin.
seeds: [0, 1, 2]
budget:
  max_steps: 5000        # gradient steps of every run, as on PointMaze
  batch_size: 256
  dataset_steps: 500000  # the recipe's default
training:
  checkpoint_every: 1000
  periodic_eval_every: 1000  # eval/success learning curves
  periodic_eval_episodes: 2  # x 5 tasks = 10 episodes per point
evaluation:
  episodes_per_task: 10      # x 5 tasks = 50 episodes per run
  random_goals: 0
  figures: false             # the trajectory and field figures are drawn over maze grids
datasets:
  fetchpush-asym:
    recipe: datasets/fetchpush.yaml
    dataset_id: qprl/fetchpush-asym-v0
    protocol: eval/fetchpush.yaml
    label: FetchPush
  fetchpush-sym:
    recipe: datasets/fetchpush.yaml
    dataset_id: qprl/fetchpush-sym-v0
    protocol: eval/fetchpush.yaml
    label: FetchPush (sym)
# The symmetric runs use the same trainer config with the dataset swapped.
methods:
  qprl: {label: QPRL, config: trainers/qprl-fetchpush.yaml, data: {actor_goals: same}}
  qrl: {label: QRL, config: trainers/qrl-fetchpush.yaml, data: {actor_goals: same}}
  crl: {label: Contrastive RL, config: trainers/crl-fetchpush.yaml}
  ddpg-her:
    label: DDPG+HER
    config: trainers/ddpg-her-fetchpush.yaml
    data: {actor_goals: same}
    model: {actor: {alpha_bc: 0.1}, her: {trajectory_bound: false}}
  sac-her:
    label: SAC+HER
    config: trainers/sac-her-fetchpush.yaml
    data: {actor_goals: same}
    model: {actor: {alpha_bc: 0.1}, her: {trajectory_bound: false}}
  gcbc: {label: GCBC, config: trainers/gcbc-fetchpush.yaml}
tables:
  table1:
    kind: main
    title: "Table 1 (FetchPush): asymmetric push costs"
    methods: [qprl, qrl, crl, ddpg-her, sac-her, gcbc]
    datasets: [fetchpush-asym]
    note: >-
      Targets to report against (not hard-coded): the paper reports QPRL 91.2% and QRL 85.5%
      success on FetchPush online with 1M environment steps; these runs are offline, from a
      fixed 500k-step dataset, with 5,000 gradient steps each.
  table2:
    kind: gap
    title: "Table 2 (FetchPush): symmetric vs asymmetric costs"
    methods: [qprl, qrl, ddpg-her]
    pairs:
      - {symmetric: fetchpush-sym, asymmetric: fetchpush-asym, label: FetchPush}
  table4:
    kind: paired
    title: "Table 4 (FetchPush): cost / C* on the episodes both methods solved"
    methods: [qprl, qrl, gcbc]
    datasets: [fetchpush-asym]
    reference: qprl
    note: >-
      Table 1's cost / C* averages each method over its own successes; this pairs episodes.
