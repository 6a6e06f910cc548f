# @package _global_
# The reward study: eq. (4)-(5)'s weights: the sonar weights' scale (w0..w7), w8, w9, the time cost and the terminal terms, one at a time from the defaults (conf/point/reward/: 13 points).
# Run: `qann sweep -m study=reward` (jobs in multirun/studies/reward/), then
# `qann sweep-report multirun/studies/reward --out reports/studies/reward`. Each job is one point on the
# validation worlds with training seeds 0-2 (study=qann's setting). Run again, it skips the jobs
# that finished; the stage cache (sweep.cache) copies the stages a point shares with one run before.
defaults:
  - qann
  - _self_
jobs: 1            # the launcher runs two jobs at once on two cores
sweep:
  name: reward
  cache: multirun/stage_cache
hydra:
  sweep:
    dir: multirun/studies/reward
    subdir: ${hydra.job.num}
  sweeper:
    params:
      +point/reward: glob(*)
