# A few-minute suite that touches both families, every table kind and four learners: the
# check that a change meant to keep behaviour (a refactor) gives the same numbers. Ids get a
# "-check" suffix, so no full-size dataset is reused or overwritten.
#   qprl bench --suite eval/suites/refactor-check.yaml   (writes eval/results/refactor-check/)
name: refactor-check
dataset_suffix: check
description: >-
  Behaviour check: QPRL, QRL, DDPG+HER and GCBC on small UMaze and FetchPush datasets, one
  seed, a few hundred steps.
seeds: [0]
budget:
  max_steps: 300
  batch_size: 64
  dataset_steps: 20000
training:
  checkpoint_every: 150
  periodic_eval_every: 150
  periodic_eval_episodes: 1
evaluation:
  episodes_per_task: 2
  random_goals: 2
  figures: true
datasets:
  umaze-asym:
    recipe: datasets/pointmaze-umaze.yaml
    dataset_id: qprl/pointmaze-umaze-asym-v0
    protocol: eval/pointmaze-umaze.yaml
    label: UMaze
  umaze-sym:
    recipe: datasets/pointmaze-umaze.yaml
    dataset_id: qprl/pointmaze-umaze-sym-v0
    protocol: eval/pointmaze-umaze.yaml
    label: UMaze (sym)
  fetchpush-asym:
    recipe: datasets/fetchpush.yaml
    dataset_id: qprl/fetchpush-asym-v0
    protocol: eval/fetchpush.yaml
    label: FetchPush
methods:
  qprl: {label: QPRL, config: "trainers/qprl-pointmaze-umaze.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-pointmaze-umaze.yaml"}
  ddpg-her: {label: DDPG+HER, config: "trainers/ddpg-her-pointmaze-umaze.yaml"}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-umaze.yaml"}
  qprl-fetch: {label: QPRL, config: trainers/qprl-fetchpush.yaml}
  gcbc-fetch: {label: GCBC, config: trainers/gcbc-fetchpush.yaml}
tables:
  table1:
    kind: main
    title: "UMaze, asymmetric costs"
    methods: [qprl, qrl, ddpg-her, gcbc]
    datasets: [umaze-asym]
  table2:
    kind: gap
    title: "UMaze, symmetric vs asymmetric"
    methods: [qprl]
    pairs:
      - {symmetric: umaze-sym, asymmetric: umaze-asym, label: UMaze}
  table3:
    kind: paired
    title: "UMaze, paired cost against QRL"
    methods: [qrl, qprl, gcbc]
    datasets: [umaze-asym]
    reference: qrl
  table4:
    kind: main
    title: "FetchPush, asymmetric costs"
    methods: [qprl-fetch, gcbc-fetch]
    datasets: [fetchpush-asym]
