# @package _global_
# BEYOND THE PAPER: the modern trainer, retrained with 10 % random actions
ann: {trainer: modern, lr_hidden: 0.01}
retrain: {epsilon: 0.1}
