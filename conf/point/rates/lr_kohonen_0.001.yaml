# @package _global_
# rates study, point lr_kohonen_0.001: eq. (7) rate ann.lr_kohonen 0.001
ann: {lr_kohonen: 0.001}
