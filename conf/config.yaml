# qann-pipeline configuration: the one source of truth. DVC composes params.yaml from it
# (`dvc config hydra.enabled True`) on `dvc exp run`; after editing conf/ by hand, run
# `qann params` before `dvc repro`. Never edit params.yaml itself.
defaults:
  - paths: default
  - env: default
  - reward: default
  - worlds: default
  - quantization: paper
  - qlearning: default
  - ann: default
  - retrain: default
  - dqn: default
  - evaluate: default
  - arm@arms.paper_literal: paper_literal   # the paper's arms (conf/arm/): the Q-ANN chain once per arm
  - arm@arms.faithful: faithful
  - arm@arms.beyond: beyond
  - power: default     # the power analysis's pilot (written by `qann power`; docs/verdicts.md)
  - _self_
  - experiment: null   # e.g. experiment=debug: tiny budgets for tests (after _self_: it may override seeds)
  - study: null        # e.g. study=qann: a cheap setting for comparing variants (validation worlds, 3 seeds)
  - variant: null      # e.g. variant=base: a named variant of the Q-ANN (conf/variant/), for studies

# Training seeds: every learner is trained once per seed. Set once from the power analysis's pilot
# (conf/power/default.yaml, seeds 100-109; rerun on 2026-12-25 after torch's float kernels were pinned):
# deciding the primary comparison against +-3 points at 80 % power on the 100 test worlds takes about
# 487 seeds of the faithful arm by the rerun (the first pilot: no number of seeds on 100 worlds, about
# 917 on 418), 0.6 h of training at the least, far beyond the 10-minute budget of `dvc repro`. No affordable
# count decides it, so every learner keeps 5 seeds (DQN's spread is not what limits any claim) and the
# report says what deciding would take.
seeds: [0, 1, 2, 3, 4]
primary_arm: faithful   # the arm whose claims the report's headline judges
# Further SB3 baselines beside the DQN (conf/baseline/: ppo, a2c, dqn), name -> its config; each is trained
# per seed by dvc.yaml's train_baseline@<name> and evaluated as a method of that name. None by default:
# PPO does not fit the 10-minute budget; `experiment=baselines` adds PPO and A2C (docs/methods.md).
baselines: {}
jobs: 2                 # seeds trained in parallel within a stage (joblib processes); 1: in-process
sweep:                  # a Hydra multirun job's settings (`qann sweep`); no stage reads them, dvc repro ignores them
  name: null            # the study the job belongs to (conf/study/<name>.yaml)
  objective: q_ann_retrained.spl  # <method>.<metric> a job returns to the sweeper (Optuna maximises it), the best point of a page
  cache: null           # the stage cache shared by jobs (studies: multirun/stage_cache, relative to where
                        # `qann sweep` runs): a stage whose inputs match a cached entry is copied, not rerun
  warm_start: null      # tuning studies (conf/study/tune_*.yaml): Optuna's first trial, tuned key -> default
