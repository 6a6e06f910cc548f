# @package _global_
# faithful: the observations labelled by the table they were recorded under
ann: {labels: recorded}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
