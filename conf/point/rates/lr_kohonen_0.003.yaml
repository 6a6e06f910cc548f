# @package _global_
# rates study, point lr_kohonen_0.003: eq. (7) rate ann.lr_kohonen 0.003
ann: {lr_kohonen: 0.003}
