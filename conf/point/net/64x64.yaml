# @package _global_
# the DQN's network: two hidden layers of 64 units (SB3's net_arch), for the tune_dqn study
dqn:
  hyperparams:
    policy_kwargs:
      net_arch: [64, 64]
