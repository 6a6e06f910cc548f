# @package _global_
# BEYOND THE PAPER: the modern trainer (softmax, cross-entropy, Adam, lr 0.01): what this network size can copy
ann: {trainer: modern, lr_hidden: 0.01}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
