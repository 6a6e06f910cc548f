# @package _global_
# faithful: retraining moves the hidden weights too (an r-scaled eq. (6) step, retrain.hidden: reward_gradient)
retrain: {epsilon: 0.0, hidden: reward_gradient}
