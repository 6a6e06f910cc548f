# A QR-DQN baseline: sb3-contrib's QRDQN("MlpPolicy") on the DQN's training env: distributional DQN, each
# action's return as n_quantiles quantiles, greedy on their mean. After rl-baselines3-zoo's LunarLander entry
# in its choices of a small network's values (exploration to 0.07 over a quarter of the budget) and the
# DQN's own values elsewhere (conf/dqn/default.yaml: its budget, replay, update schedule, net [64, 64]),
# so that the two differ by the distributional head; 50 quantiles (the zoo's 170 on a [256, 256] net).
algo: qrdqn
total_timesteps: 50000
max_steps: 500
eval_freq: 5000
eval_tasks: 100
n_envs: 1
hyperparams:
  learning_rate: 0.00063
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 128
  gamma: 0.99
  train_freq: 4
  gradient_steps: 1
  target_update_interval: 250
  exploration_fraction: 0.24
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.07
  policy_kwargs:
    net_arch: [64, 64]
    n_quantiles: 50
