# @package _global_
# BEYOND THE PAPER: the modern trainer, retrained by the Q-table's TD error with 10 % random actions
ann: {trainer: modern, lr_hidden: 0.01}
retrain: {signal: td, epsilon: 0.1}
