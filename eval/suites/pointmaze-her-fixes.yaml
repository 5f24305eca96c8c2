# The FetchPush fixes of the HER baselines carried over to PointMaze: behaviour cloning at 2.5
# against the normalised Q term, the actor on future goals of its own trajectory, and TD
# targets bounded by the observed trajectory cost (trainers/*-her-fetchpush.yaml). The maze
# configs still run BC 0.1 on the critic's goal mixture, which gives 7-14% on Medium and 0% on
# Large in the headline suite (eval/results/headline-rerun/table1.md, seeds 0-2); this suite
# is the same budget, data and evaluation with the fixes, seed 0 first.
#   qprl bench --suite eval/suites/pointmaze-her-fixes.yaml   (eval/results/pointmaze-her-fixes/)
name: pointmaze-her-fixes
description: >-
  DDPG+HER and SAC+HER on PointMaze Medium and Large (asymmetric) at 10,000 steps with the
  FetchPush fixes: BC 2.5, the actor's own future goals, trajectory-bounded TD targets.
seeds: [0, 1, 2]
budget:
  max_steps: 10000
  batch_size: 256
  dataset_steps: 1000000
training:
  checkpoint_every: 1000
  periodic_eval_every: 1000
  periodic_eval_episodes: 2
evaluation:
  episodes_per_task: 10
  random_goals: 0
  figures: false
datasets:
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
methods:
  ddpg-her-fixed:
    label: DDPG+HER, FetchPush fixes
    config: "trainers/ddpg-her-{recipe}.yaml"
    model: {actor: {alpha_bc: 2.5}, her: {trajectory_bound: true}}
    data: {actor_goals: future_geometric}
  sac-her-fixed:
    label: SAC+HER, FetchPush fixes
    config: "trainers/sac-her-{recipe}.yaml"
    model: {actor: {alpha_bc: 2.5}, her: {trajectory_bound: true}}
    data: {actor_goals: future_geometric}
tables:
  table1:
    kind: main
    title: "HER baselines with the FetchPush fixes on PointMaze, 10,000 steps, batch 256"
    methods: [ddpg-her-fixed, sac-her-fixed]
    datasets: [medium-asym, large-asym]
