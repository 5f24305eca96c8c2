# Why DDPG+HER and SAC+HER score 0% on FetchPush, at the 5,000-step budget of
# eval/suites/fetchpush.yaml (same dataset, same protocol):
#   qprl bench --suite eval/suites/fetchpush-her.yaml   (eval/results/fetchpush-her/)
# Every row trains the actor on its own future goals with trajectory-bounded TD targets (the
# fixes of eval/results/fetchpush-fixes, which alone left both at 0%) and varies the weight of
# behaviour cloning against the normalised Q term. The 0.1 shipped before lets the Q gradient
# dominate; TD3+BC's own alpha = 2.5 on Q with BC weight 1 is alpha_bc = 0.4 here; 1.0 and
# 2.5 lean further on the data. The FetchPush HER configs now ship 2.5 with both fixes, so
# every row spells out its alpha_bc.
name: fetchpush-her
description: >-
  The behaviour-cloning weight of DDPG+HER and SAC+HER on FetchPush-v4 with an asymmetric
  incline cost and a hazard strip (actor future goals and trajectory-bounded targets in every
  row).
seeds: [0, 1]
budget:
  max_steps: 5000
  batch_size: 256
  dataset_steps: 500000
training:
  checkpoint_every: 1000
  periodic_eval_every: 0
evaluation:
  episodes_per_task: 10
  random_goals: 0
  figures: false
datasets:
  fetchpush-asym:
    recipe: datasets/fetchpush.yaml
    dataset_id: qprl/fetchpush-asym-v0
    protocol: eval/fetchpush.yaml
    label: FetchPush
methods:
  ddpg-bc0.1:
    label: DDPG+HER, alpha_bc 0.1 (shipped before)
    config: trainers/ddpg-her-fetchpush.yaml
    data: {actor_goals: future_geometric}
    model: {her: {trajectory_bound: true}, actor: {alpha_bc: 0.1}}
  ddpg-bc0.4:
    label: DDPG+HER, alpha_bc 0.4 (TD3+BC)
    config: trainers/ddpg-her-fetchpush.yaml
    data: {actor_goals: future_geometric}
    model: {her: {trajectory_bound: true}, actor: {alpha_bc: 0.4}}
  ddpg-bc1:
    label: DDPG+HER, alpha_bc 1.0
    config: trainers/ddpg-her-fetchpush.yaml
    data: {actor_goals: future_geometric}
    model: {her: {trajectory_bound: true}, actor: {alpha_bc: 1.0}}
  ddpg-bc2.5:
    label: DDPG+HER, alpha_bc 2.5
    config: trainers/ddpg-her-fetchpush.yaml
    data: {actor_goals: future_geometric}
    model: {her: {trajectory_bound: true}, actor: {alpha_bc: 2.5}}
  sac-bc0.1:
    label: SAC+HER, alpha_bc 0.1 (shipped before)
    config: trainers/sac-her-fetchpush.yaml
    data: {actor_goals: future_geometric}
    model: {her: {trajectory_bound: true}, actor: {alpha_bc: 0.1}}
  sac-bc1:
    label: SAC+HER, alpha_bc 1.0
    config: trainers/sac-her-fetchpush.yaml
    data: {actor_goals: future_geometric}
    model: {her: {trajectory_bound: true}, actor: {alpha_bc: 1.0}}
  sac-bc2.5:
    label: SAC+HER, alpha_bc 2.5
    config: trainers/sac-her-fetchpush.yaml
    data: {actor_goals: future_geometric}
    model: {her: {trajectory_bound: true}, actor: {alpha_bc: 2.5}}
  gcbc: {label: GCBC, config: trainers/gcbc-fetchpush.yaml}
tables:
  table1:
    kind: main
    title: "FetchPush (asymmetric): the behaviour-cloning weight of the HER baselines, 5,000 steps"
    methods: [ddpg-bc0.1, ddpg-bc0.4, ddpg-bc1, ddpg-bc2.5, sac-bc0.1, sac-bc1, sac-bc2.5, gcbc]
    datasets: [fetchpush-asym]
