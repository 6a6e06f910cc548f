# @package _global_
# rates study, point gamma_0.95: gamma 0.95
qlearning: {gamma: 0.95}
