# Eq. (4)-(5) with signed weights (docs/design.md section 2). R_t = -sum w_i d_roi + w8 d_rg + w9 |theta_rg|.
# w0..w7 = -0.02: far from obstacles is better, but weakly: moving 0.25 m towards a wall changes the
#   sum of the facing sonars by ~1 m, i.e. R by ~0.02, far below the goal term's 0.25.
# w8 = -1.0: each metre towards the goal is worth 1.
# w9 = -0.2: turning 45 deg towards the goal is worth ~0.16, comparable to a forward step.
w: [-0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -1.0, -0.2]
collision: -5.0   # terminal term on a collision (~20 steps' worth of progress)
goal: 5.0         # terminal term when the stop rule fires
# [1/s] cost per second of each action (forward 0.5 s: -0.15, net +0.1 with its 0.25 m of
# progress; rotate 2 s: -0.6). Without it every closed loop is worth 0 and the greedy table
# rotates in place for ever (measured: 50-70 % time-outs on the training tasks at 0, paper
# preset); 0.3 gave 76-86 % greedy success with the signed preset over seeds 0-2 (0.05: 56 %,
# 0.2: 84 %, 0.5: 82 %, seed 0).
time_cost: 0.3
