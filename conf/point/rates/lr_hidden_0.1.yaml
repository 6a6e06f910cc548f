# @package _global_
# rates study, point lr_hidden_0.1: eq. (6) rate ann.lr_hidden 0.1
ann: {lr_hidden: 0.1}
