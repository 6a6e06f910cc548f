# @package _global_
# The deep-RL baselines beside the DQN: PPO and A2C (conf/baseline/), trained per seed on the same training
# env and selected on the same validation tasks as the DQN, evaluated and reported as methods `ppo` and `a2c`.
# Not in the default `dvc repro` (its 10-minute budget has no room for them; docs/methods.md has the figures);
# `qann params experiment=baselines` then `dvc repro`, or `dvc exp run -S experiment=baselines`.
defaults:
  - /baseline@baselines.ppo: ppo
  - /baseline@baselines.a2c: a2c
