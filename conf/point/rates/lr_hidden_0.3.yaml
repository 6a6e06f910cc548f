# @package _global_
# rates study, point lr_hidden_0.3: eq. (6) rate ann.lr_hidden 0.3
ann: {lr_hidden: 0.3}
