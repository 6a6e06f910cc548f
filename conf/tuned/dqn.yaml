# @package _global_
# The best point of multirun/studies/tune_dqn by dqn.spl (0.6838), written by `qann sweep-best`:
# dqn.hyperparams.learning_rate=0.00010716093154162976 +point/net=256x256 dqn.hyperparams.exploration_fraction=0.478750217387052 dqn.hyperparams.exploration_final_eps=0.09366763195250476 dqn.hyperparams.target_update_interval=100 dqn.total_timesteps=50000
defaults:
- /point/net: 256x256
- _self_
dqn:
  hyperparams:
    learning_rate: 0.00010716093154162976
    exploration_fraction: 0.478750217387052
    exploration_final_eps: 0.09366763195250476
    target_update_interval: 100
  total_timesteps: 50000
