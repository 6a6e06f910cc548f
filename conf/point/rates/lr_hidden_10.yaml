# @package _global_
# rates study, point lr_hidden_10: eq. (6) rate ann.lr_hidden 10
ann: {lr_hidden: 10.0}
