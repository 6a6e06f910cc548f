# The power analysis's pilot (written by `qann power multirun/studies/pilot/0 --conf conf/power/default.yaml`;
# do not edit by hand). The seed counts in conf/config.yaml were set once from these figures.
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
