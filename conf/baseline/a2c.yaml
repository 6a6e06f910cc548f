# An A2C baseline: stable-baselines3 A2C("MlpPolicy") on the DQN's training env, after rl-baselines3-zoo's
# LunarLander entry (8 envs, n_steps 5, learning rate 7.7e-4 (the zoo decays it linearly; constant here),
# entropy 1e-5, its 200,000 steps); gamma 0.99 and net [64, 64] as the DQN's. Selection as the DQN's.
algo: a2c
total_timesteps: 200000
max_steps: 500
eval_freq: 5000
eval_tasks: 100
n_envs: 8
hyperparams:
  n_steps: 5
  gamma: 0.99
  ent_coef: 0.00001
  learning_rate: 0.00077
  policy_kwargs:
    net_arch: [64, 64]
