# @package _global_
# rates study, point alpha_omega_0.7: alpha = 1 / (1 + n)^0.7
qlearning:
  alpha: {omega: 0.7}
