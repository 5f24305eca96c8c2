# A one-hour smoke version of eval/suites/pointmaze.yaml: every table, one seed, a smaller
# budget and smaller datasets (ids get a "-smoke" suffix, so full-size datasets are never
# reused or overwritten). Numbers from it are a check that the pipeline works end to end, not
# results to quote.
#   qprl bench --suite eval/suites/pointmaze-smoke.yaml      (writes eval/results/pointmaze-smoke/)
# 31 runs x 1 seed. Projected on this 2-core CPU from the measured speeds (see the full suite):
# about 4 min of dataset builds (200k steps each), 32 min of training and 20 min of start-up
# and evaluation (measured ~26 s start-up and 17-58 s evaluation per run) = about 1 hour on an
# otherwise idle machine; up to twice that while other jobs share it.
name: pointmaze-smoke
dataset_suffix: smoke
description: >-
  Smoke test of the full suite: QPRL against QRL, Contrastive RL, DDPG+HER, SAC+HER and GCBC
  on smaller PointMaze datasets with asymmetric terrain costs and hazards, plus the symmetric
  twins and the QPRL ablations, one seed.
seeds: [0]
budget:
  max_steps: 3000
  batch_size: 256
  dataset_steps: 200000
training:
  checkpoint_every: 1000
  periodic_eval_every: 1000  # eval/success learning curves (1 episode per task each time)
  periodic_eval_episodes: 1
evaluation:
  episodes_per_task: 4       # x 5 tasks = 20 episodes per run
  random_goals: 0
  figures: false
datasets:
  umaze-asym:
    recipe: datasets/pointmaze-umaze.yaml
    dataset_id: qprl/pointmaze-umaze-asym-v0
    protocol: eval/pointmaze-umaze.yaml
    label: UMaze
  medium-asym:
    recipe: datasets/pointmaze-medium.yaml
    dataset_id: qprl/pointmaze-medium-asym-v0
    protocol: eval/pointmaze-medium.yaml
    label: Medium
  large-asym:
    recipe: datasets/pointmaze-large.yaml
    dataset_id: qprl/pointmaze-large-asym-v0
    protocol: eval/pointmaze-large.yaml
    label: Large
  umaze-sym:
    recipe: datasets/pointmaze-umaze.yaml
    dataset_id: qprl/pointmaze-umaze-sym-v0
    protocol: eval/pointmaze-umaze.yaml
    label: UMaze (sym)
  medium-sym:
    recipe: datasets/pointmaze-medium.yaml
    dataset_id: qprl/pointmaze-medium-sym-v0
    protocol: eval/pointmaze-medium.yaml
    label: Medium (sym)
  large-sym:
    recipe: datasets/pointmaze-large.yaml
    dataset_id: qprl/pointmaze-large-sym-v0
    protocol: eval/pointmaze-large.yaml
    label: Large (sym)
# {maze} is filled in from the dataset's recipe. The symmetric runs use the same (asymmetric)
# trainer config with the dataset swapped, so the two differ only in the data.
methods:
  qprl: {label: QPRL, config: "trainers/qprl-pointmaze-{maze}.yaml", data: {actor_goals: same}}
  qrl: {label: QRL, config: "trainers/qrl-pointmaze-{maze}.yaml", data: {actor_goals: same}}
  crl: {label: Contrastive RL, config: "trainers/crl-pointmaze-{maze}.yaml"}
  ddpg-her: {label: DDPG+HER, config: "trainers/ddpg-her-pointmaze-{maze}.yaml"}
  sac-her: {label: SAC+HER, config: "trainers/sac-her-pointmaze-{maze}.yaml"}
  gcbc: {label: GCBC, config: "trainers/gcbc-pointmaze-{maze}.yaml"}
  qprl-no-constraint:
    label: QPRL w/o constraint
    config: "trainers/qprl-ablation-no-constraint-pointmaze-{maze}.yaml"
    data: {actor_goals: same}
  qprl-metric:
    label: QPRL w/ metric (not quasimetric)
    config: "trainers/qprl-ablation-metric-pointmaze-{maze}.yaml"
    data: {actor_goals: same}
  qprl-linear-phi:
    label: QPRL w/ linear Phi
    config: "trainers/qprl-ablation-linear-phi-pointmaze-{maze}.yaml"
    data: {actor_goals: same}
  qprl-no-lyapunov:
    label: QPRL w/o Lyapunov layer
    config: "trainers/qprl-ablation-no-lyapunov-pointmaze-{maze}.yaml"
    data: {actor_goals: same}
tables:
  table1:
    kind: main
    title: "Table 1: PointMaze with asymmetric traversal costs"
    methods: [qprl, qrl, crl, ddpg-her, sac-her, gcbc]
    datasets: [umaze-asym, medium-asym, large-asym]
    note: >-
      Targets to report against (not hard-coded): QPRL at least matching QRL's success and beating
      it on cost efficiency; OGBench reports QRL at 82% (medium) / 86% (large) on its pointmaze
      navigate datasets with 1M gradient steps at batch 1024 on a GPU, far beyond this budget.
  table2:
    kind: gap
    title: "Table 2: symmetric vs asymmetric costs (the asymmetric performance gap)"
    methods: [qprl, qrl, ddpg-her]
    pairs:
      - {symmetric: umaze-sym, asymmetric: umaze-asym, label: UMaze}
      - {symmetric: medium-sym, asymmetric: medium-asym, label: Medium}
      - {symmetric: large-sym, asymmetric: large-asym, label: Large}
  table3:
    kind: ablation
    title: "Table 3: QPRL ablations on PointMaze Medium (asymmetric)"
    methods: [qprl, qprl-no-constraint, qprl-metric, qprl-linear-phi, qprl-no-lyapunov]
    datasets: [medium-asym]
    reference: qprl
    note: >-
      The paper claims about 4x more constraint violations without the Lyapunov layer; the
      "Hazards vs QPRL" column is that ratio here.
