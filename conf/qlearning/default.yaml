# Tabular Q-learning, eq. (2)-(3), with the paper's protocol (section VI).
gamma: 0.9                 # the paper's discount
episodes: 1000             # per training world ("1000 groups of training")
episodes_per: world        # world: 1000 per world cycling over its 10 starts; start: 1000 per start
order: interleaved         # worlds round-robin, so one table learns them all without forgetting
max_steps: 5000            # per training episode (the paper)
alpha:
  schedule: visits         # alpha_n = max(min, 1 / (1 + n(s, m))^omega)
  omega: 1.0               # the sample average: sum alpha = inf, sum alpha^2 < inf (Robbins-Monro).
                           # Measured (seed 0, 5000 episodes): omega 1.0 / min 0 learned steadily
                           # (signed: greedy 0.48 -> 0.88); a floor of 0.02 with omega 0.7 swung
                           # between 0.40 and 0.78 from one evaluation to the next
  value: 0.1               # used by schedule: constant
  min: 0.0
epsilon:                   # linear from start to end over the first 60 % of episodes, then end
  start: 1.0
  end: 0.05
  decay_share: 0.6
convergence:               # stop early when max |dQ| over the last `window` episodes < tol
  window: 200              # (with the alpha floor it rarely triggers: the budget runs out first)
  tol: 0.001
eval_every: 250            # greedy evaluation on all training tasks every 250 episodes (20 in all)
eval_max_steps: 500        # a greedy table that loops never ends: cut its evaluation here
record_last: 300           # observations of the last 300 episodes go into the ANN's data set
init_q: 0.0
keep: best                 # the table at the best greedy evaluation: the paper stops Q-learning
                           # once the robot finds good collision-free paths (section VI)
export:                    # how export_qtable gathers the ANN's samples (greedy rollouts)
  greedy_max_steps: 500
  max_state_repeats: 3     # a looping rollout adds each state at most 3 times
