# @package _global_
# faithful: 20 % random actions while retraining
retrain: {epsilon: 0.2}
