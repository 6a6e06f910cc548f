# @package _global_
# faithful: retraining signed by R_t (eq. 4), the paper's words
retrain: {epsilon: 0.0, signal: R}
