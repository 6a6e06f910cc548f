# @package _global_
# Tuning the Q-ANN with Optuna (TPE; trial 0 runs the defaults, sweep.warm_start), maximising the
# retrained Q-ANN's SPL on the VALIDATION worlds, mean over training seeds 0-2 (study=qann's setting):
# eq. (1)'s a, the rates of eq. (6), eq. (7) and retraining, retraining's exploration, and the reward
# (eq. 4-5: the shape of its weights as one of the reward study's points, the time cost and the
# terminal terms). The same trials and seeds as tune_dqn.
# Run: `qann sweep -m study=tune_qann` (trials in multirun/studies/tune_qann/, Optuna's best in its
# optimization_results.yaml), then `qann sweep-report multirun/studies/tune_qann --out
# reports/studies/tune_qann` and `qann sweep-best multirun/studies/tune_qann --out
# conf/tuned/qann.yaml`.
defaults:
  - qann
  - override /hydra/sweeper: optuna
  - _self_
jobs: 1
sweep:
  name: tune_qann
  objective: q_ann_retrained.spl
  cache: multirun/stage_cache
  warm_start:          # Optuna's trial 0: the defaults (checked against the config), so tuning starts there
    ann.a: 4
    ann.lr_hidden: 1.0
    ann.lr_kohonen: 0.01
    retrain.lr: 0.001
    retrain.epsilon: 0.1
    +point/reward: base
    reward.time_cost: 0.3
    reward.collision: -5.0
    reward.goal: 5.0
hydra:
  sweep:
    dir: multirun/studies/tune_qann
    subdir: ${hydra.job.num}
  sweeper:
    _target_: hydra_plugins.qann_tuning.WarmStartOptunaSweeper   # optuna's, its trial 0 the defaults (qann_pipeline.sweeps.tuning)
    direction: maximize
    study_name: tune_qann
    n_trials: 12
    n_jobs: 2          # trials per batch: the launcher runs them at once
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: 0
      n_startup_trials: 6   # trial 0 (the defaults) and 5 random ones, then TPE
    params:
      ann.a: int(interval(1, 10))
      ann.lr_hidden: tag(log, interval(0.1, 10.0))
      ann.lr_kohonen: tag(log, interval(0.001, 0.1))
      retrain.lr: tag(log, interval(0.0001, 0.01))
      retrain.epsilon: interval(0.0, 0.3)
      +point/reward: choice(base, sonar_scale_0, sonar_scale_0.5, sonar_scale_2, w8_-2, w9_0, w9_-0.5)
      reward.time_cost: interval(0.05, 0.6)
      reward.collision: interval(-10.0, -2.0)
      reward.goal: interval(2.0, 10.0)
