# @package _global_
# faithful: 10 % random actions while retraining
retrain: {epsilon: 0.1}
