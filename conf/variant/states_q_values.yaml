# @package _global_
# faithful: one row per visited state, its Q values as soft targets
ann: {samples: states, targets: q_values}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
