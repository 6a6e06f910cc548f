# The DQN baseline: stable-baselines3 DQN("MlpPolicy"), device cpu. `hyperparams` are SB3's own
# keyword arguments, in the manner of rl-baselines3-zoo's hyperparameter files (these follow its
# LunarLander-v2 entry, a task of similar size: small continuous observation, few actions).
#
# Budget: 200,000 env steps, half of what tabular Q-learning used on the same tasks under the
# paper's protocol (~380,000 steps), but on the continuous observation a function approximator
# needs far fewer samples than a table; the EvalCallback curve (reports/plots/train_dqn_curve.csv)
# shows whether it had levelled off by then. ~2-3 minutes on one core here.
total_timesteps: 200000
seed: 0
max_steps: 500          # per training episode, as the env's default (the evaluation's limit too)
eval_freq: 10000        # EvalCallback every 10,000 steps
eval_tasks: 10          # on 10 training tasks (the first two of each world)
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
    net_arch: [256, 256]
