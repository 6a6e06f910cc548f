# @package _global_
# rates study, point alpha_min_0.01: alpha floor 0.01
qlearning:
  alpha: {min: 0.01}
