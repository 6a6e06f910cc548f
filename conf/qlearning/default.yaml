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
convergence:               # the stopping test (converged_at in the metrics)
  rule: max_dq             # max_dq: max |dQ| over the last `window` episodes < tol (new pairs still get
                           #   alpha = 1, so it is never met); policy: at each of the last stable_evals
                           #   greedy evaluations at most policy_tol of the states updated >= min_visits
                           #   times changed their greedy action since the evaluation before, and their
                           #   success rates lie within stable_tol (single flips go on for ever: near-ties)
  window: 200
  tol: 0.001
  min_visits: 20
  policy_tol: 0.02
  stable_evals: 3
  stable_tol: 0.05
  stop: true               # end training when met (the paper), or only record converged_at
eval_every: 250            # greedy evaluation every 250 episodes on every validation task (the training tasks when none)
eval_max_steps: 500        # a greedy table that loops never ends: cut its evaluation here
record_last: 300           # observations of the last 300 episodes go into the ANN's data set
init_q: 0.0
keep: best                 # the table at the best greedy evaluation: the paper stops Q-learning
                           # once the robot finds good collision-free paths (section VI)
export:                    # how export_qtable gathers the ANN's samples (greedy rollouts)
  greedy_max_steps: 500
  max_state_repeats: 3     # a looping rollout adds each state at most 3 times
