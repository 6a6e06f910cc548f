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
  - experiment: null   # e.g. experiment=debug: tiny budgets for tests
  - _self_
