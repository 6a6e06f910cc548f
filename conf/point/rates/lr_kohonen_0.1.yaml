# @package _global_
# rates study, point lr_kohonen_0.1: eq. (7) rate ann.lr_kohonen 0.1
ann: {lr_kohonen: 0.1}
