# The DQN as a baseline entry: the same trainer and values as the pipeline's own DQN (conf/dqn/default.yaml,
# dvc.yaml's train_dqn), for a second DQN beside it, e.g. `+baseline@baselines.dqn_big=dqn
# baselines.dqn_big.hyperparams.policy_kwargs.net_arch=[256,256]`.
defaults:
  - /dqn@_here_: default
  - _self_
algo: dqn
