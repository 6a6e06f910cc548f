# @package _global_
# rates study, point alpha_constant_0.05: alpha constant 0.05
qlearning:
  alpha: {schedule: constant, value: 0.05}
