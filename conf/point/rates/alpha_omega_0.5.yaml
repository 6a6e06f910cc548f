# @package _global_
# rates study, point alpha_omega_0.5: alpha = 1 / (1 + n)^0.5
qlearning:
  alpha: {omega: 0.5}
