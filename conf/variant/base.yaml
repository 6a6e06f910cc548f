# @package _global_
# the current defaults, unchanged (since the study: retraining explores with retrain.epsilon 0.1)
