# Reward-driven retraining (section V.B): the winner's output row moves towards h when r_t > 0 and
# away when r_t < 0. The kept weights are those of the best greedy evaluation on the validation
# tasks (the supervised start included). The ANN-only arm (DESIGN.md section 2) uses the same rule.
episodes: 500        # 10 passes over the 50 training tasks
lr: 0.001            # a tenth of the supervised eq. (7) rate: "micro-regulating" only
hidden: frozen       # frozen: W_ij stays; reward_gradient: W_ij takes an r_t-scaled eq. (6) step
lr_hidden: 0.001
signal: r            # what signs the update: r (eq. 5's r_t, as Q-learning used), R (eq. 4's R_t: the paper's
                     # "if the signal R_t is positive"), td (beyond the paper: the Q-table's TD error as critic)
epsilon: 0.1         # share of random actions while retraining (the update then applies to the action taken);
                     # the study (reports/studies/qann/) chose 0.1 on the validation worlds: retrained
                     # success 0.65 against 0.48 without exploration and 0.52 with 0.2 (seeds 0-2)
max_steps: 500       # per episode, as the env's default
eval_every: 100      # episodes between greedy evaluations on the validation tasks
ann_only_evals: 10   # validation evaluations along the ANN-only arm's step budget
