# @package _global_
# The hidden study: eq. (1)'s constant a over 1..10 (n = round(sqrt(15) + a) = 5..14 hidden units),
# with each trainer (conf/point/trainer/: paper, eq. 6-7; modern, the Adam/cross-entropy ablation at its
# own rate 0.01): 20 points, all on the
# default Q-tables (trained once, then copied from the stage cache).
# Run: `qann sweep -m study=hidden` (jobs in multirun/studies/hidden/), then
# `qann sweep-report multirun/studies/hidden --out reports/studies/hidden`. Each job is one point on
# the validation worlds with training seeds 0-2 (study=qann's setting).
defaults:
  - qann
  - _self_
jobs: 1
sweep:
  name: hidden
  cache: multirun/stage_cache
hydra:
  sweep:
    dir: multirun/studies/hidden
    subdir: ${hydra.job.num}
  sweeper:
    params:
      ann.a: 1.0,2.0,3.0,4.0,5.0,6.0,7.0,8.0,9.0,10.0
      +point/trainer: paper,modern   # conf/point/trainer/: each trainer with its own rate
