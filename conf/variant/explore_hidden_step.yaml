# @package _global_
# faithful: explore, and retraining moves the hidden weights too
retrain: {epsilon: 0.1, hidden: reward_gradient}
