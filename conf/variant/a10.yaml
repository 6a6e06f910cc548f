# @package _global_
# faithful: eq. (1) with a = 10 (n = 14 hidden units)
ann: {a: 10}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
