# Reward-driven retraining (section V.B): the winner's output row moves towards h when r_t > 0 and
# away when r_t < 0. The kept weights are those of the best greedy evaluation on the validation
# tasks (the supervised start included). The ANN-only arm (docs/design.md section 2): the ann_only_* keys below.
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
# The ANN-only arm (stage ann_only): the same network from random weights, trained by reward alone for
# the Q-learning plus retraining steps of its seed. Its rule whatever `hidden` says: the signed eq. (7)
# step on the output rows and the r_t-scaled eq. (6) step on W_ij (hidden: reward_gradient), with the
# same signal (td falls back to r: no table), epsilon, max_steps and the best validation point kept.
# Chosen on the validation worlds (kept validation success, mean of seeds 0-2, full budgets): with the
# spread start, (lr, lr_hidden) = (3e-5, 1e-3) 0.53, (3e-5, 3e-4) 0.46, (3e-5, 3e-3) 0.46, (1e-5, 1e-3) 0.36,
# (1e-4, 1e-3) 0.41, (1e-4, 3e-3) 0.43, (3e-4, 1e-3) 0.17, (1e-3, 1e-3) 0.05; W_ij frozen at lr 3e-5 0.11.
# The uniform start stays a constant (always-forward) policy: 0.01 frozen at 1e-3 (the former arm), 0.03
# at (3e-5, 1e-3). With these values the stage gets 0.46-0.60 over seeds 0-4 (status learned).
ann_only_lr: 0.00003        # its output rows' rate
ann_only_lr_hidden: 0.001   # its W_ij's rate
ann_only_start: spread      # its rows' random start. uniform: each in (0, 1)^n, all far from torch's small
                            # hidden activations (within ~0.04 of one point), so one row wins everywhere;
                            # spread: each at h(x) of a random input x, so each motion action wins somewhere
ann_only_bootstrap: 2000    # resamples (validation worlds, then tasks) of its status's interval: "learned" when
                            # its kept validation success is clear above every constant action's and random's
