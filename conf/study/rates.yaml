# @package _global_
# The rates study: the learning rates: the alpha schedule (constant, omega) and its floor, gamma, ann.lr_hidden (eq. 6), ann.lr_kohonen (eq. 7), retrain.lr, one at a time from the defaults (conf/point/rates/: 24 points; the 13 that keep the Q-learning settings share their Q-tables through the stage cache).
# Run: `qann sweep -m study=rates` (jobs in multirun/studies/rates/), then
# `qann sweep-report multirun/studies/rates --out reports/studies/rates`. Each job is one point on the
# validation worlds with training seeds 0-2 (study=qann's setting). Run again, it skips the jobs
# that finished; the stage cache (sweep.cache) copies the stages a point shares with one run before.
defaults:
  - qann
  - _self_
jobs: 1            # the launcher runs two jobs at once on two cores
sweep:
  name: rates
  cache: multirun/stage_cache
hydra:
  sweep:
    dir: multirun/studies/rates
    subdir: ${hydra.job.num}
  sweeper:
    params:
      +point/rates: glob(*)
