# The DQN baseline: stable-baselines3 DQN("MlpPolicy"), device cpu. `hyperparams` are SB3's own
# keyword arguments, in the manner of rl-baselines3-zoo's hyperparameter files (these follow its
# LunarLander-v2 entry, a task of similar size: small continuous observation, few actions).
#
# Budget and network, per seed: 50,000 env steps with net [64, 64], chosen from the validation
# learning curve over 5 seeds (seeds 0-4, exact cone, 100,000 steps, then SB3 EvalCallback on the 100
# validation tasks every 10,000 steps): mean validation success 0.55, 0.73, 0.77, 0.77 at 10k-40k
# steps, then 0.72, 0.68, 0.65, 0.68, 0.66, 0.66 up to 100k: it peaks at 30k-40k and never gets
# better after. [64, 64] trains at ~2,100 steps/s against ~1,400 for [256, 256] on one thread,
# and with one seed [256, 256] at 200k steps reached 72.8 % test success (ray sensor) against
# 77.6 % for a 50k-step [64, 64] sweep job. The EvalCallback (every 5,000 steps) keeps the best
# policy (now the engine's evaluations, the same schedule), so the budget only caps the search.
total_timesteps: 50000
max_steps: 500          # per training episode, as the env's default (the evaluation's limit too)
eval_freq: 5000         # a validation evaluation every 5,000 env steps (on the rollout engine)
eval_tasks: 100         # on the 100 validation tasks; the policy of the best success rate is kept
# sub-envs of the training vector env. Measured on seeds 100-102 (validation every 5,000 env steps):
# 4 sub-envs with train_freq 1 (the same gradient steps per transition as 1 sub-env with 4) trained
# 1.46x faster (59 s against 87 s a seed) but its mean validation success was lower at 9 of the 10
# checkpoints (best 0.79 against 0.81): kept at 1.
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
  exploration_fraction: 0.12
  exploration_initial_eps: 1.0
  exploration_final_eps: 0.05
  policy_kwargs:
    net_arch: [64, 64]
