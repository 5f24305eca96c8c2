# What holds the value learners back on FetchPush (asymmetric incline costs), at the 5,000-step
# budget of eval/suites/fetchpush.yaml (same dataset, same protocol):
#   qprl bench --suite eval/suites/fetchpush-fixes.yaml   (eval/results/fetchpush-fixes/)
# The HER rows add the actor's own future goals (so behaviour cloning only clones actions that
# were heading for their goal) and TD targets bounded below by the observed trajectory cost.
name: fetchpush-fixes
description: >-
  The actor's own future goals and trajectory-bounded TD targets for DDPG+HER, SAC+HER and
  QPRL on FetchPush-v4 with an asymmetric incline cost and a hazard strip.
seeds: [0]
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
  ddpg-her:
    label: DDPG+HER (shipped)
    config: trainers/ddpg-her-fetchpush.yaml
    data: {actor_goals: same}
    model: {actor: {alpha_bc: 0.1}, her: {trajectory_bound: false}}
  ddpg-her-geo:
    label: DDPG+HER + actor future goals
    config: trainers/ddpg-her-fetchpush.yaml
    data: {actor_goals: future_geometric}
    model: {actor: {alpha_bc: 0.1}, her: {trajectory_bound: false}}
  ddpg-her-geo-bound:
    label: DDPG+HER + actor future goals + trajectory bound
    config: trainers/ddpg-her-fetchpush.yaml
    data: {actor_goals: future_geometric}
    model: {her: {trajectory_bound: true}, actor: {alpha_bc: 0.1}}
  sac-her:
    label: SAC+HER (shipped)
    config: trainers/sac-her-fetchpush.yaml
    data: {actor_goals: same}
    model: {actor: {alpha_bc: 0.1}, her: {trajectory_bound: false}}
  sac-her-geo-bound:
    label: SAC+HER + actor future goals + trajectory bound
    config: trainers/sac-her-fetchpush.yaml
    data: {actor_goals: future_geometric}
    model: {her: {trajectory_bound: true}, actor: {alpha_bc: 0.1}}
  qprl: {label: QPRL (critic's goals), config: trainers/qprl-fetchpush.yaml, data: {actor_goals: same}}
  qprl-geo:
    label: QPRL + actor future goals
    config: trainers/qprl-fetchpush.yaml
    data: {actor_goals: future_geometric}
  gcbc: {label: GCBC, config: trainers/gcbc-fetchpush.yaml}
tables:
  table1:
    kind: main
    title: "FetchPush (asymmetric): actor goals and bounded TD targets, 5,000 steps"
    methods: [ddpg-her, ddpg-her-geo, ddpg-her-geo-bound, sac-her, sac-her-geo-bound, qprl,
              qprl-geo, gcbc]
    datasets: [fetchpush-asym]
