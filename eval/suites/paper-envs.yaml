# The paper's other three environments (Section 5, Table 1): Asymmetric GridWorld (Discrete(4)),
# MountainCar (Discrete(3)) and LunarLander (continuous engines), offline, asymmetric costs.
#   qprl bench --suite eval/suites/paper-envs.yaml              (writes eval/results/paper-envs/)
#   qprl bench --suite eval/suites/paper-envs.yaml --dry-run    (what would run)
# Budget: 5,000 gradient steps at batch 256 for every run (the 5,000-step tables' budget, half
# the headline's 10,000: the three environments x five methods x three seeds are ~2 hours of
# this 2-core machine at 5,000 steps). QPRL, QRL and GCBC with 3 seeds, DDPG+HER and SAC+HER
# (the discrete SAC of Christodoulou 2019 on the discrete envs) with 2. The GridWorld symmetric
# twin gives the asymmetric gap for QPRL and QRL.
# The 'sampled' table evaluates the same checkpoints at action temperature 0.5 (qprl eval
# --temperature): rows that train nothing.
# The 'actions' table covers the other action space of MountainCar (continuous) and
# LunarLander (discrete engines), with QPRL, QRL and GCBC.
name: paper-envs
description: >-
  QPRL against QRL, GCBC, DDPG+HER and SAC+HER on the paper's Asymmetric GridWorld, MountainCar
  and LunarLander, offline, with asymmetric costs, at 5,000 gradient steps.
seeds: [0, 1, 2]
budget:
  max_steps: 5000
  batch_size: 256
  dataset_steps: 200000 # the GridWorld and MountainCar recipes' size; LunarLander sets its own
training:
  checkpoint_every: 1000
  periodic_eval_every: 0
evaluation:
  random_goals: 0
  figures: false
datasets:
  gridworld-asym:
    recipe: datasets/gridworld.yaml
    dataset_id: qprl/gridworld-asym-v0
    protocol: eval/gridworld.yaml
    steps: 200000
    label: GridWorld
  gridworld-sym:
    recipe: datasets/gridworld.yaml
    dataset_id: qprl/gridworld-sym-v0
    protocol: eval/gridworld.yaml
    steps: 200000
    label: GridWorld (sym)
  mountaincar-asym:
    recipe: datasets/mountaincar.yaml
    dataset_id: qprl/mountaincar-asym-v0
    protocol: eval/mountaincar.yaml
    steps: 200000
    label: MountainCar
  lunarlander-asym:
    recipe: datasets/lunarlander-continuous.yaml
    dataset_id: qprl/lunarlander-continuous-asym-v0
    protocol: eval/lunarlander-continuous.yaml
    steps: 1000000
    label: LunarLander
  mountaincar-continuous-asym:
    recipe: datasets/mountaincar-continuous.yaml
    dataset_id: qprl/mountaincar-continuous-asym-v0
    protocol: eval/mountaincar-continuous.yaml
    steps: 200000
    label: MountainCar (continuous)
  lunarlander-discrete-asym:
    recipe: datasets/lunarlander.yaml
    dataset_id: qprl/lunarlander-asym-v0
    protocol: eval/lunarlander.yaml
    steps: 1000000
    label: LunarLander (discrete)
methods:
  qprl: {label: QPRL, config: "trainers/qprl-{recipe}.yaml"}
  qrl: {label: QRL, config: "trainers/qrl-{recipe}.yaml"}
  gcbc: {label: GCBC, config: "trainers/gcbc-{recipe}.yaml"}
  ddpg-her: {label: DDPG+HER, config: "trainers/ddpg-her-{recipe}.yaml", seeds: [0, 1]}
  sac-her: {label: SAC+HER, config: "trainers/sac-her-{recipe}.yaml", seeds: [0, 1]}
  # The same checkpoints acting by sampling the actor's distribution sharpened to p^2 (qprl eval
  # --temperature 0.5) instead of greedily; train nothing (GridWorld and MountainCar only: the
  # continuous LunarLander has no discrete distribution to sample).
  qprl-t0.5: {label: "QPRL, sampled at T = 0.5", evaluates: qprl, temperature: 0.5}
  qrl-t0.5: {label: "QRL, sampled at T = 0.5", evaluates: qrl, temperature: 0.5}
  gcbc-t0.5: {label: "GCBC, sampled at T = 0.5", evaluates: gcbc, temperature: 0.5}
  # The waypoint planner over the learned distance (qprl eval --planner): every free cell a
  # landmark (the farthest-point draw stops at the map's 330 distinct cells), waypoints two
  # logged steps apart. The controller that follows them is the method's own actor, or a
  # GCBC trained on near goals (future goals at gamma 0.9, a mean of 10 steps ahead, against
  # the shipped 0.99): the planner needs a controller that reaches cells two moves away, and
  # the shipped GCBC reaches 64% of those (gamma 0.9: 77%; adjacent cells 87% vs 100%;
  # scripts/gridworld_reach.py on the seed-0 checkpoints).
  gcbc-local: {label: "GCBC, near goals (gamma 0.9)", config: "trainers/gcbc-{recipe}.yaml",
               data: {gamma: 0.9}}
  qprl-planner: {label: "QPRL + planner", evaluates: qprl,
                 planner: {landmarks: 1000, reach_steps: 2}}
  qrl-planner: {label: "QRL + planner", evaluates: qrl,
                planner: {landmarks: 1000, reach_steps: 2}}
  qprl-planner-gcbc: {label: "QPRL + planner, near-goal GCBC acts", evaluates: qprl,
                      planner: {landmarks: 1000, reach_steps: 2}, controller: gcbc-local}
  qrl-planner-gcbc: {label: "QRL + planner, near-goal GCBC acts", evaluates: qrl,
                     planner: {landmarks: 1000, reach_steps: 2}, controller: gcbc-local}
  # The same planner rows breaking loops: a greedy controller that comes back to a cell with
  # the same target repeats the same cycle (a bump into a wall is the shortest), so it gets
  # its best move not yet tried from there (qprl eval --planner --break-loops).
  qprl-planner-gcbc-loops: {label: "QPRL + planner, near-goal GCBC acts, breaking loops",
                            evaluates: qprl, controller: gcbc-local,
                            planner: {landmarks: 1000, reach_steps: 2, break_loops: true}}
  qrl-planner-gcbc-loops: {label: "QRL + planner, near-goal GCBC acts, breaking loops",
                           evaluates: qrl, controller: gcbc-local,
                           planner: {landmarks: 1000, reach_steps: 2, break_loops: true}}
  # A standalone constraint-cost critic Q_c on the same data (trains for its config's 10,000
  # steps, ~4 minutes; acts as no policy), and the planner rows filtered through it: a move
  # with Q_c above delta is replaced by the controller's most preferred safe move. At gamma_c
  # 0.5 a move into a hazard scores about 1 and one that could enter on the next move at most
  # 0.5, so delta 0.5 blocks the entering moves and leaves the route to the planner.
  qc: {label: "Q_c", config: "trainers/constraint-critic-{recipe}.yaml", policy: false,
       max_steps: 10000}
  qprl-planner-gcbc-shield: {label: "QPRL + planner, near-goal GCBC acts, breaking loops, + shield",
                             evaluates: qprl, controller: gcbc-local,
                             planner: {landmarks: 1000, reach_steps: 2, break_loops: true},
                             shield: {critic: qc, delta: 0.5}}
  qrl-planner-gcbc-shield: {label: "QRL + planner, near-goal GCBC acts, breaking loops, + shield",
                            evaluates: qrl, controller: gcbc-local,
                            planner: {landmarks: 1000, reach_steps: 2, break_loops: true},
                            shield: {critic: qc, delta: 0.5}}
  # The model-based check instead of the learned critic: a move is refused when a linear
  # model of the logged moves (one-hot actions; exact on this data: all 1,510 logged
  # entries and no other step) puts it in a hazard (qprl eval --shield-lookahead 1), and the
  # planner routes round hazard cells (--avoid-hazards).
  qprl-planner-gcbc-safe: {label: "QPRL + planner, near-goal GCBC acts, breaking loops, round hazards, + one-step lookahead",
                           evaluates: qprl, controller: gcbc-local,
                           planner: {landmarks: 1000, reach_steps: 2, break_loops: true,
                                     avoid_hazards: true},
                           shield: {lookahead: 1}}
  qrl-planner-gcbc-safe: {label: "QRL + planner, near-goal GCBC acts, breaking loops, round hazards, + one-step lookahead",
                          evaluates: qrl, controller: gcbc-local,
                          planner: {landmarks: 1000, reach_steps: 2, break_loops: true,
                                    avoid_hazards: true},
                          shield: {lookahead: 1}}
tables:
  table1:
    kind: main
    title: "The paper's other environments (asymmetric costs, 5,000 steps)"
    methods: [qprl, qrl, gcbc, ddpg-her, sac-her]
    datasets: [gridworld-asym, mountaincar-asym, lunarlander-asym]
    note: >-
      The paper's Table 1 (online): GridWorld QPRL 92.5% success (QRL 87.3), LunarLander 88.9%
      (QRL 81.4), MountainCar normalised return -95.6 (QRL -108.4). GridWorld's C* is exact
      (Dijkstra on the grid); MountainCar's and LunarLander's is the noise-free expert's cost on
      the same episode, a reference rather than a bound.
  sampled:
    kind: main
    title: "Greedy and sampled discrete actions (the same checkpoints, 5,000 steps)"
    methods: [qprl, qprl-t0.5, qrl, qrl-t0.5, gcbc, gcbc-t0.5]
    datasets: [gridworld-asym, mountaincar-asym]
    note: >-
      GridWorld is deterministic: a greedy policy whose argmax points into a wall once repeats
      that step until the episode ends; sampling walks out of it, at a longer path.
  planner:
    kind: main
    title: "GridWorld: the waypoint planner over the learned distance (the same checkpoints)"
    methods: [qprl, qprl-planner, qprl-planner-gcbc, qprl-planner-gcbc-loops,
              qprl-planner-gcbc-shield, qprl-planner-gcbc-safe, qrl, qrl-planner,
              qrl-planner-gcbc, qrl-planner-gcbc-loops, qrl-planner-gcbc-shield,
              qrl-planner-gcbc-safe, gcbc, gcbc-local]
    datasets: [gridworld-asym]
    note: >-
      The tasks are 23-68 moves; the dataset's goal segments average 42 steps, and a greedy
      policy that once steps into a wall repeats it to the end of the episode. The planner
      routes over landmark cells with the learned distance, leaves a waypoint as soon as it is
      reached, and drops one the controller has not reached in 3 x reach_steps steps
      (replanning round it for that episode).
  safety:
    kind: safety
    title: "GridWorld: hazards with the planner, behind the Q_c shield (delta 0.5), and routed round hazards behind the one-step lookahead"
    methods: [qprl-planner-gcbc, qprl-planner-gcbc-loops, qprl-planner-gcbc-shield,
              qprl-planner-gcbc-safe, qrl-planner-gcbc, qrl-planner-gcbc-loops,
              qrl-planner-gcbc-shield, qrl-planner-gcbc-safe]
    datasets: [gridworld-asym]
    reference: qrl-planner-gcbc-loops
  actions:
    kind: main
    title: "The other action spaces: continuous MountainCar, discrete LunarLander (5,000 steps)"
    methods: [qprl, qrl, gcbc]
    datasets: [mountaincar-continuous-asym, lunarlander-discrete-asym]
  table2:
    kind: gap
    title: "GridWorld: symmetric vs asymmetric costs"
    methods: [qprl, qrl]
    pairs:
      - {symmetric: gridworld-sym, asymmetric: gridworld-asym, label: GridWorld}
  table4:
    kind: paired
    title: "Cost / C* on the episodes both methods solved"
    methods: [qprl, qrl, gcbc]
    datasets: [gridworld-asym, mountaincar-asym, lunarlander-asym]
    reference: qprl
