# @package _global_
# Tiny budgets for tests and smoke runs: `qann params experiment=debug`, `dvc exp run -S experiment=debug`.
worlds:
  train: {n_worlds: 2, goals_per_world: 1, starts_per_goal: 3}
  unseen: {n_worlds: 3, goals_per_world: 2, starts_per_goal: 1}
qlearning:
  episodes: 40
  max_steps: 300
  eval_every: 20
  eval_max_steps: 100
  record_last: 20
  export: {greedy_max_steps: 100}
ann:
  epochs: 5
  patience: 5
retrain:
  episodes: 6
  max_steps: 100
  eval_every: 3
