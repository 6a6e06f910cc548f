# @package _global_
# hidden study, trainer paper: eq. (6) on W_ij and eq. (7) on the output rows, the defaults' rates
