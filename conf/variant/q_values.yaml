# @package _global_
# faithful: the observations, each with its state's Q values as soft targets
ann: {targets: q_values}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
