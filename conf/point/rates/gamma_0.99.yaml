# @package _global_
# rates study, point gamma_0.99: gamma 0.99
qlearning: {gamma: 0.99}
