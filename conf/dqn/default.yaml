# The DQN baseline: stable-baselines3 DQN("MlpPolicy"), device cpu. `hyperparams` are SB3's own
# keyword arguments, in the manner of rl-baselines3-zoo's hyperparameter files (these follow its
# LunarLander-v2 entry, a task of similar size: small continuous observation, few actions).
#
# Budget and network, per seed: 100,000 env steps with net [64, 64]. With one seed, [256, 256] at
# 200,000 steps reached 72.8 % test success (ray sensor) while a 50,000-step [64, 64] sweep job
# reached 77.6 %: the bigger budget and net bought nothing here, and [64, 64] trains at ~2,100
# steps/s against ~1,400 on one thread. 100,000 steps is a quarter of Q-learning's ~400,000; the
# EvalCallback on the validation tasks every 10,000 steps keeps the best policy, so the budget only
# caps the search: the validation curves over seeds (reports/plots/train_dqn_curve.csv, the
# report's learning-speed figure) show where it levels off.
total_timesteps: 100000
max_steps: 500          # per training episode, as the env's default (the evaluation's limit too)
eval_freq: 10000        # EvalCallback every 10,000 steps
eval_tasks: 100         # on the 100 validation tasks; the policy of the best success rate is kept
hyperparams:
  learning_rate: 0.00063
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 128
  gamma: 0.99
  train_freq: 4
  gradient_steps: 1
  target_update_interval: 250
  exploration_fraction: 0.12
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
  policy_kwargs:
    net_arch: [64, 64]
