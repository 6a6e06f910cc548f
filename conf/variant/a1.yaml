# @package _global_
# faithful: eq. (1) with a = 1 (n = 5 hidden units)
ann: {a: 1}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
