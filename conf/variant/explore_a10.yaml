# @package _global_
# faithful: explore with eq. (1)'s a = 10 (n = 14)
ann: {a: 10}
retrain: {epsilon: 0.1}
