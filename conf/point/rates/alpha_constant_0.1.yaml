# @package _global_
# rates study, point alpha_constant_0.1: alpha constant 0.1
qlearning:
  alpha: {schedule: constant, value: 0.1}
