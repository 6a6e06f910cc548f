# A PPO baseline: stable-baselines3 PPO("MlpPolicy"), device cpu, on the DQN's training env (the rollout
# engine's vector env, 4 motion actions, observations scaled to [0, 1]). `hyperparams` are SB3's own keyword
# arguments after rl-baselines3-zoo's LunarLander entry (a task of similar size: a small continuous
# observation, few discrete actions): n_steps 1024 x 16 envs there, 256 x 8 here (the same 2,048 steps a
# rollout at half the envs), batch 64, 4 epochs, GAE 0.98, entropy 0.01; gamma 0.99 as the DQN's (episodes
# of at most 500 steps), net [64, 64] as the DQN's. The budget is 4x the DQN's: on-policy learners need
# more env steps for the same number of updates. Selection as the DQN's: the validation tasks on the
# rollout engine every 5,000 env steps, the best success kept.
algo: ppo
total_timesteps: 200000
max_steps: 500
eval_freq: 5000
eval_tasks: 100
n_envs: 8
hyperparams:
  n_steps: 256
  batch_size: 64
  n_epochs: 4
  gamma: 0.99
  gae_lambda: 0.98
  ent_coef: 0.01
  learning_rate: 0.0003
  policy_kwargs:
    net_arch: [64, 64]
