# The paper's comparison on PointMaze (issue 5; DESIGN.md sections 5-6), under one budget:
#   qprl bench --suite eval/suites/pointmaze.yaml            (writes eval/results/pointmaze/)
#   qprl bench --suite eval/suites/pointmaze.yaml --dry-run  (what would run, and the estimate)
# Table 1: every method on UMaze / Medium / Large with asymmetric costs. Table 2: symmetric vs
# asymmetric success for QPRL, QRL and DDPG+HER. Table 3: the QPRL ablations on Medium.
# Table 4: cost / C* of QRL and GCBC against QPRL on the evaluation episodes both solved.
# 93 runs = (6 methods x 3 mazes + 3 methods x 3 symmetric twins + 4 ablations) x 3 seeds,
# ordered seed by seed, so every cell has a first number after about a third of the time.
#
# Budget, sized on this 2-core CPU with two single-threaded runs side by side. Measured there
# (2-up, 1 thread each, batch 256, width 256): QPRL 19.4, QRL 23.0, CRL 18.6, DDPG+HER 26.6,
# SAC+HER 31.4 and GCBC 92.6 gradient steps/s (about half that while other jobs share the
# machine). Per run on top of training: ~2 min to load a 1M-step dataset (GoalDataModule reads
# it episode by episode), 20-60 s of final evaluation (failing policies run full-length
# episodes) and ~5-10 s per periodic evaluation. Projection at 5,000 steps: ~0.25 h of
# dataset builds + 2.7 h of training + 2.6 h of start-up and evaluation = about 5.5 hours on
# an otherwise idle machine. Measured since the data module keeps a flat copy of each dataset
# (start-up ~1 min less per run): seed 0's 31 runs took 83 min with --jobs 2 while a FetchPush
# dataset build and bench shared the CPU, so the whole suite takes about 4-4.5 hours.
# Stop it any time: it resumes, and the tables show what finished.
# Keys: qprl_offline/bench/suite.py (unknown keys are errors).
name: pointmaze
description: >-
  QPRL against QRL, Contrastive RL, DDPG+HER, SAC+HER and GCBC on the D4RL-style PointMaze
  datasets relabelled with asymmetric terrain costs and hazards, plus the symmetric twins and
  the QPRL ablations.
seeds: [0, 1, 2]
budget:
  max_steps: 5000        # gradient steps of every run (the trainer configs' own 20,000 is ~4x this)
  batch_size: 256
  dataset_steps: 1000000 # D4RL Maze2D size, the recipes' default
training:
  checkpoint_every: 1000
  periodic_eval_every: 1000  # eval/success learning curves
  periodic_eval_episodes: 2  # x 5 tasks = 10 episodes per point (x 3 seeds in the plots)
evaluation:
  episodes_per_task: 10      # x 5 tasks = 50 episodes per run (the protocols' default)
  random_goals: 0
  figures: true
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
  table4:
    kind: paired
    title: "Table 4: cost / C* on the episodes both methods solved (asymmetric mazes)"
    methods: [qprl, qrl, gcbc]
    datasets: [umaze-asym, medium-asym, large-asym]
    reference: qprl
    note: >-
      Table 1's cost / C* averages each method over its own successes; this pairs episodes, so
      the target "QPRL beats QRL on cost efficiency" is read here without the selection effect.
