# The paper_literal arm: every choice as printed, the paper's own numbers (qann_pipeline.core.arms;
# docs/arms.md has the table). Composed into arms.paper_literal; `+arm@_global_=paper_literal`
# applies it to the base config (a sweep of one chain).
reward:                   # eq. (4)-(5) only: no terminal terms, no time cost
  collision: 0.0
  goal: 0.0
  time_cost: 0.0
ann:
  samples: states         # "input the state-action pairs in the Q table": one row per visited state
  output_rule: winner     # eq. (7) as printed: the winning row towards h
  steps: sample           # "suppose the value is 0.01": a per-sample step
  lr_hidden: 0.01         # eq. (6)
  lr_kohonen: 0.01        # eq. (7)
retrain:
  signal: R               # "if the signal R_t is positive"
  epsilon: 0.0            # the paper names no exploration
