# @package _global_
# The tuned configs on the TEST worlds beside the defaults: two jobs (conf/point/tuned/): `default` (the
# defaults) and `tuned` (the Q-ANN's best point of tune_qann and DQN's of tune_dqn, conf/tuned/, written by
# `qann sweep-best`), each with every method but the ANN-only arm, on training seeds 5-9: neither the
# seeds (tuning used 0-2) nor the worlds (tuning used the validation worlds) were seen while tuning.
# Run: `qann sweep -m study=tuned`, then `qann sweep-report multirun/studies/tuned --out reports/studies/tuned`.
seeds: [5, 6, 7, 8, 9]
jobs: 1
evaluate:
  split: test
  methods: [q_only, q_ann, q_ann_retrained, dqn, straight_to_goal]
  perturbations: []
  trajectory_worlds: 0
sweep:
  name: tuned
  cache: multirun/stage_cache
hydra:
  sweep:
    dir: multirun/studies/tuned
    subdir: ${hydra.job.num}
  sweeper:
    params:
      +point/tuned: glob(*)
