# MountainCar's normalised return (the paper's Table 1 metric for this environment) beside
# success and cost / C*, on the discrete (MountainCar-v0) and continuous
# (MountainCarContinuous-v0) cars, offline, asymmetric costs.
#   qprl bench --suite eval/suites/mountaincar-return.yaml   (writes eval/results/mountaincar-return/)
# Budget: the paper-envs suite's, 5,000 gradient steps at batch 256 on the 200,000-step
# datasets; QPRL, QRL and GCBC with 3 seeds, DDPG+HER and SAC+HER (a discrete SAC on the
# discrete car) with 2. QPRL and QRL also train on the discrete car's symmetric twin (both
# directions 0.55 per unit of force) for the asymmetric gap.
# Every run's evaluation also runs the noise-free scripted expert and a uniformly random
# policy on the same seeded episodes (evaluation.reference), so the normalised return is
# 100 (R - R_random) / (R_expert - R_random): the expert at 100, random acting at 0. R is the
# protocol's: success_bonus on arrival minus the episode's cost under the asymmetric model.
name: mountaincar-return
description: >-
  QPRL against QRL, GCBC, DDPG+HER and SAC+HER on the asymmetric MountainCar, both action
  spaces, with the normalised return against the scripted expert, at 5,000 gradient steps.
seeds: [0, 1, 2]
budget:
  max_steps: 5000
  batch_size: 256
  dataset_steps: 200000
training:
  checkpoint_every: 1000
  periodic_eval_every: 0
evaluation:
  episodes_per_task: 20
  random_goals: 0
  figures: false
  reference: true
datasets:
  mountaincar-asym:
    recipe: datasets/mountaincar.yaml
    dataset_id: qprl/mountaincar-asym-v0
    protocol: eval/mountaincar.yaml
    steps: 200000
    label: MountainCar
  mountaincar-sym:
    recipe: datasets/mountaincar.yaml
    dataset_id: qprl/mountaincar-sym-v0
    protocol: eval/mountaincar.yaml
    steps: 200000
    label: MountainCar (sym)
  mountaincar-continuous-asym:
    recipe: datasets/mountaincar-continuous.yaml
    dataset_id: qprl/mountaincar-continuous-asym-v0
    protocol: eval/mountaincar-continuous.yaml
    steps: 200000
    label: MountainCar (continuous)
methods:
  qprl: {label: QPRL, config: "trainers/qprl-{recipe}.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-{recipe}.yaml"}
  gcbc: {label: GCBC, config: "trainers/gcbc-{recipe}.yaml"}
  ddpg-her: {label: DDPG+HER, config: "trainers/ddpg-her-{recipe}.yaml", seeds: [0, 1]}
  sac-her: {label: SAC+HER, config: "trainers/sac-her-{recipe}.yaml", seeds: [0, 1]}
tables:
  table1:
    kind: main
    title: "MountainCar: success, cost / C* and the normalised return (asymmetric costs, 5,000 steps)"
    methods: [qprl, qrl, gcbc, ddpg-her, sac-her]
    datasets: [mountaincar-asym, mountaincar-continuous-asym]
    note: >-
      The paper's Table 1 (online, MountainCar-v0): normalised return QPRL -95.6 ± 4.1, QRL
      -108.4 ± 6.7, Contrastive RL -118.3, DDPG+HER -125.5, SAC+HER -121.2. The paper does not
      give its normalisation; its values are negative, so it is not this one (expert 100,
      random 0), and the two scales cannot be compared, only the ordering of the methods.
      C* is the cheaper of the noise-free expert's two pumping modes on the same episode.
  table2:
    kind: gap
    title: "MountainCar: symmetric vs asymmetric costs"
    methods: [qprl, qrl]
    pairs:
      - {symmetric: mountaincar-sym, asymmetric: mountaincar-asym, label: MountainCar}
  costs:
    kind: main
    title: "MountainCar: the same learners under the symmetric and the asymmetric cost"
    methods: [qprl, qrl]
    datasets: [mountaincar-sym, mountaincar-asym]
    note: >-
      Each column's C* is the cheaper noise-free pumping mode under that column's cost. Under
      the symmetric cost the two modes cost about the same; under the asymmetric one pumping
      only on descents costs about a fifth, and the learners do not find it.
  table4:
    kind: paired
    title: "MountainCar: cost / C* on the episodes both methods solved"
    methods: [qprl, qrl, gcbc]
    datasets: [mountaincar-asym, mountaincar-continuous-asym]
    reference: qprl
