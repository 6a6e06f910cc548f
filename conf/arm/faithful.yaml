# The faithful arm, the primary one: the paper's rules as printed (eq. 7 winner-only, no
# exploration in retraining, no terminal reward terms), the values the paper leaves open chosen
# on the validation worlds (qann_pipeline.core.arms; docs/arms.md has the table). Every value marked
# "tune_faithful" is trial 9 of that study (reports/studies/tune_faithful/: Optuna over this
# column, 10 trials on seeds 0-2, the retrained Q-ANN's validation success 0.397 [0.21, 0.60]
# against 0.023 for the arm before the study); the rest is fixed by the paper.
reward:                   # eq. (4)-(5) only: no terminal terms, no time cost
  w: [-0.01, -0.01, -0.01, -0.01, -0.01, -0.01, -0.01, -0.01, -1.0, -0.2]   # tune_faithful (sonar weights x0.5)
  collision: 0.0
  goal: 0.0
  time_cost: 0.0
qlearning:
  epsilon:                # tune_faithful
    end: 0.1872126727823805
    decay_share: 0.5438043833834033
ann:
  output_rule: winner     # eq. (7) as printed: the winning row towards h
  steps: sample           # tune_faithful: a step after every sample
  lr_hidden: 0.010589082061584962    # tune_faithful (eq. 6)
  lr_kohonen: 0.09963908343902698    # tune_faithful (eq. 7; the top of the study's range, 0.1)
  input_scaling: standard            # tune_faithful (z-scored inputs)
  samples: observations              # tune_faithful
retrain:
  signal: r               # tune_faithful: r_t (eq. 5, the paper's "reinforcement signal")
  lr: 0.008869010698031442           # tune_faithful
  epsilon: 0.0            # no exploration while retraining
