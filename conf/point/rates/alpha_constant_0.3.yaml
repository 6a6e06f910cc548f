# @package _global_
# rates study, point alpha_constant_0.3: alpha constant 0.3
qlearning:
  alpha: {schedule: constant, value: 0.3}
