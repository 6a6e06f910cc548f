# @package _global_
# rates study, point alpha_min_0.05: alpha floor 0.05
qlearning:
  alpha: {min: 0.05}
