# @package _global_
# rates study, point lr_hidden_3: eq. (6) rate ann.lr_hidden 3
ann: {lr_hidden: 3.0}
