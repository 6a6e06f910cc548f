# @package _global_
# The quantization study: the state's levels: the presets (paper, signed, fine), the sonar near/far edge, the goal-distance edges and the first bearing edge, one at a time from the defaults (conf/point/quantization/: 10 points).
# Run: `qann sweep -m study=quantization` (jobs in multirun/studies/quantization/), then
# `qann sweep-report multirun/studies/quantization --out reports/studies/quantization`. Each job is one point on the
# validation worlds with training seeds 0-2 (study=qann's setting). Run again, it skips the jobs
# that finished; the stage cache (sweep.cache) copies the stages a point shares with one run before.
defaults:
  - qann
  - _self_
jobs: 1            # the launcher runs two jobs at once on two cores
sweep:
  name: quantization
  cache: multirun/stage_cache
hydra:
  sweep:
    dir: multirun/studies/quantization
    subdir: ${hydra.job.num}
  sweeper:
    params:
      +point/quantization: glob(*)
