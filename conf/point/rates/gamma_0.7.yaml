# @package _global_
# rates study, point gamma_0.7: gamma 0.7
qlearning: {gamma: 0.7}
