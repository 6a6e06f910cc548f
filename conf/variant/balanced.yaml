# @package _global_
# faithful: every action weighs the same in the supervised loss (forward is about half the labels)
ann: {class_weights: balanced}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
