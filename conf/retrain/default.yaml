# Reward-driven retraining (section V.B): the winner's output row moves towards h when r_t > 0 and
# away when r_t < 0. The kept weights are those of the best greedy evaluation on the validation
# tasks (the supervised start included). The ANN-only arm (DESIGN.md section 2) uses the same rule.
episodes: 500        # 10 passes over the 50 training tasks
lr: 0.001            # a tenth of the supervised eq. (7) rate: "micro-regulating" only
hidden: frozen       # frozen: W_ij stays; reward_gradient: W_ij takes an r_t-scaled eq. (6) step
lr_hidden: 0.001
max_steps: 500       # per episode, as the env's default
eval_every: 100      # episodes between greedy evaluations on the validation tasks
ann_only_evals: 10   # validation evaluations along the ANN-only arm's step budget
