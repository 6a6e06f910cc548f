paths:
  train_worlds: data/worlds/train
  test_worlds: data/worlds/test
  validation_worlds: data/worlds/validation
  structured_worlds: data/worlds/structured
  qtable_dir: data/qtable
  export_dir: data/export
  qann_dir: data/models/qann
  qann_retrained_dir: data/models/qann_retrained
  ann_only_dir: data/models/ann_only
  dqn_dir: data/models/dqn
  models: data/models
  arms: data/arms
  reports: reports
  metrics: reports/metrics
  summaries: reports/summaries
  headline: reports/headline
  timings: logs/timings
  plots: reports/plots
  eval: reports/eval
  families: reports/eval/families
  arm_reports: reports/arms
  baseline_reports: reports/baselines
  figures: reports/figures
  qtable: data/qtable/qtable.npz
  tables: data/export/tables.parquet
  samples: data/export/samples.parquet
  validation_samples: data/export/validation_samples.parquet
  qann: data/models/qann/qann.pt
  qann_retrained: data/models/qann_retrained/qann_retrained.pt
  ann_only: data/models/ann_only/ann_only.pt
  dqn: data/models/dqn/dqn.zip
  episodes: reports/eval/episodes.csv
  trajectories: reports/eval/trajectories.csv
  robustness: reports/eval/robustness.csv
  report: reports/report.md
  qlearn_curve: reports/plots/qlearn_curve.csv
  qlearn_windows: reports/plots/qlearn_windows.csv
  qlearn_greedy: reports/plots/qlearn_greedy.csv
  train_ann_curve: reports/plots/train_ann_curve.csv
  retrain_ann_curve: reports/plots/retrain_ann_curve.csv
  retrain_ann_evals: reports/plots/retrain_ann_evals.csv
  train_dqn_curve: reports/plots/train_dqn_curve.csv
  train_baseline_curve: reports/plots/train_baseline_curve.csv
  ann_only_evals: reports/plots/ann_only_evals.csv
  learning_speed: reports/plots/learning_speed.csv
env:
  robot:
    radius: 0.25
    max_speed: 1.0
    max_turn_rate: 1.74
  sonar:
    angles_deg:
    - 90.0
    - 50.0
    - 30.0
    - 10.0
    - -10.0
    - -30.0
    - -50.0
    - -90.0
    min_range: 0.1
    max_range: 5.0
    cone_deg: 30.0
    model: cone
    rays_per_cone: 1
    noise_std: 0.0
    dropout: 0.0
  actions:
    forward:
      v: 0.5
      omega: 0.0
      duration: 0.5
    left:
      v: 0.15
      omega: 1.5707963267948966
      duration: 0.5
    right:
      v: 0.15
      omega: -1.5707963267948966
      duration: 0.5
    rotate:
      v: 0.0
      omega: 1.5707963267948966
      duration: 2.0
    stop:
      v: 0.0
      omega: 0.0
      duration: 0.5
  goal_radius: 0.3
  max_steps: 500
  max_chord_angle: 0.2
reward:
  w:
  - -0.02
  - -0.02
  - -0.02
  - -0.02
  - -0.02
  - -0.02
  - -0.02
  - -0.02
  - -1.0
  - -0.2
  collision: -5.0
  goal: 5.0
  time_cost: 0.3
worlds:
  seed: 0
  train:
    n_worlds: 5
    goals_per_world: 1
    starts_per_goal: 10
  test:
    n_worlds: 100
    goals_per_world: 5
    starts_per_goal: 1
  validation:
    n_worlds: 20
    goals_per_world: 5
    starts_per_goal: 1
  generator:
    size:
    - 10.0
    - 10.0
    n_obstacles:
    - 10
    - 16
    shape_mix:
      rect: 1.0
      circle: 1.0
      polygon: 1.0
    rect_side:
    - 0.4
    - 2.0
    circle_radius:
    - 0.25
    - 0.8
    polygon_radius:
    - 0.4
    - 1.0
    polygon_vertices:
    - 3
    - 7
    min_start_goal_distance: 4.0
    start_clearance: 0.15
    max_attempts: 200
  limits:
    max_obstacles: 20000
    max_polygon_vertices: 256
    max_size: 1000.0
    max_tasks: 10000
    max_file_mb: 100.0
    max_map_pixels: 64000000
  structured:
    n_worlds: 24
    tasks_per_world: 3
    kinds:
    - rooms
    - corridor
    - u_trap
    - wall
    size:
    - 10.0
    - 10.0
    wall_thickness: 0.2
    door_width:
    - 0.9
    - 1.4
    min_start_goal_distance: 4.0
    start_clearance: 0.15
    max_attempts: 200
    maps:
    - examples/maps/office.yaml
    map_tasks: 10
quantization:
  name: paper
  sonar_edges:
  - 0.75
  goal_distance_edges:
  - 1.0
  - 3.0
  bearing_edges:
  - 0.3
  - 1.5707963267948966
  bearing_signed: false
qlearning:
  gamma: 0.9
  episodes: 1000
  episodes_per: world
  order: interleaved
  max_steps: 5000
  alpha:
    schedule: visits
    omega: 1.0
    value: 0.1
    min: 0.0
  epsilon:
    start: 1.0
    end: 0.05
    decay_share: 0.6
  convergence:
    rule: max_dq
    window: 200
    tol: 0.001
    min_visits: 20
    policy_tol: 0.02
    stable_evals: 3
    stable_tol: 0.05
    stop: true
  eval_every: 250
  eval_max_steps: 500
  record_last: 300
  init_q: 0.0
  keep: best
  export:
    greedy_max_steps: 500
    max_state_repeats: 3
ann:
  a: 4.0
  trainer: paper
  lr_hidden: 1.0
  lr_kohonen: 0.01
  score_scale: 5.0
  epochs: 150
  batch_size: 32
  patience: 30
  val_share: 0.2
  min_visits: 1
  samples: observations
  labels: kept
  targets: greedy
  class_weights: none
  steps: batch
  output_rule: lvq1
  input_scaling: minmax
  dagger:
    rounds: 0
    epochs: 30
    max_steps: 500
retrain:
  episodes: 500
  lr: 0.001
  hidden: frozen
  lr_hidden: 0.001
  signal: r
  epsilon: 0.1
  max_steps: 500
  eval_every: 100
  ann_only_evals: 10
  ann_only_lr: 3.0e-05
  ann_only_lr_hidden: 0.001
  ann_only_start: spread
  ann_only_bootstrap: 2000
dqn:
  total_timesteps: 50000
  max_steps: 500
  eval_freq: 5000
  eval_tasks: 100
  n_envs: 1
  hyperparams:
    learning_rate: 0.00063
    buffer_size: 50000
    learning_starts: 1000
    batch_size: 128
    gamma: 0.99
    train_freq: 4
    gradient_steps: 1
    target_update_interval: 250
    exploration_fraction: 0.12
    exploration_initial_eps: 1.0
    exploration_final_eps: 0.05
    policy_kwargs:
      net_arch:
      - 64
      - 64
evaluate:
  methods:
  - q_only
  - q_ann
  - q_ann_retrained
  - ann_only
  - dqn
  - straight_to_goal
  - bug2
  - random
  max_steps: 500
  bootstrap_samples: 2000
  seed: 0
  trajectory_worlds: 3
  on_invalid_world: skip
  split: test
  families:
  - structured
  straight_to_goal:
    near: 0.5
    bearing_tolerance: 0.3
  bug2:
    near: 0.45
    follow_distance: 0.5
    lost_distance: 0.9
    heading_tolerance: 0.4
    mline_tolerance: 0.15
    leave_margin: 0.3
    min_follow_steps: 3
  perturbations:
  - noise_std: 0.02
  - noise_std: 0.05
  - noise_std: 0.1
  - dropout: 0.1
arms:
  paper_literal:
    reward:
      collision: 0.0
      goal: 0.0
      time_cost: 0.0
    ann:
      samples: states
      output_rule: winner
      steps: sample
      lr_hidden: 0.01
      lr_kohonen: 0.01
    retrain:
      signal: R
      epsilon: 0.0
  faithful:
    reward:
      w:
      - -0.01
      - -0.01
      - -0.01
      - -0.01
      - -0.01
      - -0.01
      - -0.01
      - -0.01
      - -1.0
      - -0.2
      collision: 0.0
      goal: 0.0
      time_cost: 0.0
    qlearning:
      epsilon:
        end: 0.1872126727823805
        decay_share: 0.5438043833834033
    ann:
      output_rule: winner
      steps: sample
      lr_hidden: 0.010589082061584962
      lr_kohonen: 0.09963908343902698
      input_scaling: standard
      samples: observations
    retrain:
      signal: r
      lr: 0.008869010698031442
      epsilon: 0.0
  beyond: {}
power:
  pilot:
    study: conf/study/pilot.yaml
    seeds:
    - 100
    - 101
    - 102
    - 103
    - 104
    - 105
    - 106
    - 107
    - 108
    - 109
    split: validation
    worlds: 20
    level: 0.95
    power: 0.8
    wall_s_per_seed: 4.51
  figures:
    C1_success_vs_q_only:
      delta: 0.03
      mean: 0.017
      var_seed: 0.010681
      var_world: 0.005425
      var_resid: 0.048186
      per_seed_var_test: 0.011163
      world_floor_var_test: 5.4e-05
      seeds_needed: 487
      min_worlds: 71
      worlds_planned: 142
      seeds_needed_at_planned_worlds: 283
    C1_spl_vs_q_only:
      delta: 0.03
      mean: -0.01951
      var_seed: 0.004565
      var_world: 0.003452
      var_resid: 0.026791
      per_seed_var_test: 0.004833
      world_floor_var_test: 3.5e-05
      seeds_needed: 114
      min_worlds: 45
      worlds_planned: 100
      seeds_needed_at_planned_worlds: 114
    C1_success_vs_ann_only:
      delta: 0.03
      mean: -0.061
      var_seed: 0.063722
      var_world: 0.001315
      var_resid: 0.066212
      per_seed_var_test: 0.064384
      world_floor_var_test: 1.3e-05
      seeds_needed: 1006
      min_worlds: 18
      worlds_planned: 100
      seeds_needed_at_planned_worlds: 1006
    C1_spl_vs_ann_only:
      delta: 0.03
      mean: -0.059853
      var_seed: 0.050163
      var_world: 0.001728
      var_resid: 0.035483
      per_seed_var_test: 0.050518
      world_floor_var_test: 1.7e-05
      seeds_needed: 844
      min_worlds: 23
      worlds_planned: 100
      seeds_needed_at_planned_worlds: 844
seeds:
- 0
- 1
- 2
- 3
- 4
primary_arm: faithful
baselines: {}
jobs: 2
sweep:
  name: null
  objective: q_ann_retrained.spl
  cache: null
  warm_start: null
