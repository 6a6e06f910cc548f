# @package _global_
# rates study, point gamma_0.8: gamma 0.8
qlearning: {gamma: 0.8}
