# @package _global_
# faithful: the paper's training set, one row per visited state (mean observation, visit-weighted)
ann: {samples: states}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
