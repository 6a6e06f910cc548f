# @package _global_
# Tuning the DQN baseline with Optuna (TPE; trial 0 runs the defaults, sweep.warm_start), maximising
# its SPL on the VALIDATION worlds, mean over training seeds 0-2: the learning rate, the network,
# exploration, the target network's interval and the step budget (up to the default's 50,000). The
# same trials and seeds as tune_qann.
# Run: `qann sweep -m study=tune_dqn`, then `qann sweep-report multirun/studies/tune_dqn --out
# reports/studies/tune_dqn` and `qann sweep-best multirun/studies/tune_dqn --out conf/tuned/dqn.yaml`.
defaults:
  - qann
  - override /hydra/sweeper: optuna
  - _self_
jobs: 1
evaluate:
  methods: [dqn]       # the Q-learning stages are skipped: nobody reads them
sweep:
  name: tune_dqn
  objective: dqn.spl
  cache: multirun/stage_cache
  warm_start:          # Optuna's trial 0: the defaults (checked against the config), so tuning starts there
    dqn.hyperparams.learning_rate: 0.00063
    +point/net: 64x64
    dqn.hyperparams.exploration_fraction: 0.12
    dqn.hyperparams.exploration_final_eps: 0.05
    dqn.hyperparams.target_update_interval: 250
    dqn.total_timesteps: 50000
hydra:
  sweep:
    dir: multirun/studies/tune_dqn
    subdir: ${hydra.job.num}
  sweeper:
    _target_: hydra_plugins.qann_tuning.WarmStartOptunaSweeper   # optuna's, its trial 0 the defaults (qann_pipeline.sweeps.tuning)
    direction: maximize
    study_name: tune_dqn
    n_trials: 12
    n_jobs: 2
    sampler:
      _target_: optuna.samplers.TPESampler
      seed: 0
      n_startup_trials: 6   # trial 0 (the defaults) and 5 random ones, then TPE
    params:
      dqn.hyperparams.learning_rate: tag(log, interval(0.0001, 0.003))
      +point/net: choice(32x32, 64x64, 128x128, 256x256)
      dqn.hyperparams.exploration_fraction: interval(0.05, 0.5)
      dqn.hyperparams.exploration_final_eps: interval(0.01, 0.1)
      dqn.hyperparams.target_update_interval: choice(100, 250, 1000, 2500)
      dqn.total_timesteps: choice(20000, 35000, 50000)
