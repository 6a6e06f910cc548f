# @package _global_
# Tuning the faithful arm (conf/arm/faithful.yaml; docs/arms.md): Optuna (TPE; trial 0 runs the arm as
# it was before the study, sweep.warm_start) over the values the paper leaves open, within the arm's
# column only: eq. (6)'s step (per sample or batch) and rate, eq. (7)'s rate (the winner-only rule as
# printed stays), the input scaling and the training set, the retraining signal (R_t or r_t) and rate,
# Q-learning's epsilon schedule, and the shape of eq. (4)'s weights (one of the reward study's points);
# no exploration while retraining and no terminal reward terms (the arm fixes them). It maximises the
# retrained Q-ANN's SUCCESS on the VALIDATION worlds (the primary claim is on success), mean over
# training seeds 0-2 (study=qann's setting); the test worlds stay unseen.
# Run: `qann sweep -m study=tune_faithful` (trials in multirun/studies/tune_faithful/), then
# `qann sweep-report multirun/studies/tune_faithful --out reports/studies/tune_faithful`; the best
# trial's values go into conf/arm/faithful.yaml by hand, with this study named beside them.
defaults:
  - qann
  - /arm@_global_: faithful
  - override /hydra/sweeper: optuna
  - _self_
jobs: 1
sweep:
  name: tune_faithful
  objective: q_ann_retrained.success_rate
  cache: multirun/stage_cache
  warm_start:          # Optuna's trial 0: the arm before the study
    ann.steps: batch
    ann.lr_hidden: 1.0
    ann.lr_kohonen: 0.01
    ann.input_scaling: minmax
    ann.samples: observations
    retrain.signal: r
    retrain.lr: 0.001
    qlearning.epsilon.end: 0.05
    qlearning.epsilon.decay_share: 0.6
    +point/reward: base
hydra:
  sweep:
    dir: multirun/studies/tune_faithful
    subdir: ${hydra.job.num}
  sweeper:
    _target_: hydra_plugins.qann_tuning.WarmStartOptunaSweeper
    direction: maximize
    study_name: tune_faithful
    n_trials: 16
    n_jobs: 2
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: 0
      n_startup_trials: 8   # trial 0 (the arm before the study) and 7 random ones, then TPE
    params:
      ann.steps: choice(batch, sample)
      ann.lr_hidden: tag(log, interval(0.003, 3.0))
      ann.lr_kohonen: tag(log, interval(0.001, 0.1))
      ann.input_scaling: choice(minmax, standard, log_sonar)
      ann.samples: choice(observations, states)
      retrain.signal: choice(r, R)
      retrain.lr: tag(log, interval(0.0001, 0.01))
      qlearning.epsilon.end: interval(0.01, 0.2)
      qlearning.epsilon.decay_share: interval(0.3, 0.9)
      +point/reward: choice(base, sonar_scale_0, sonar_scale_0.5, sonar_scale_2, w8_-2, w9_0, w9_-0.5)
