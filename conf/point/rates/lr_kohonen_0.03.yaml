# @package _global_
# rates study, point lr_kohonen_0.03: eq. (7) rate ann.lr_kohonen 0.03
ann: {lr_kohonen: 0.03}
