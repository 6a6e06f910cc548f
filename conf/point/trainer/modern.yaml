# @package _global_
# hidden study, trainer modern (BEYOND THE PAPER): softmax cross-entropy with Adam on every weight at Adam's
# rate 0.01 (variant=modern's; ann.lr_hidden is Adam's rate under this trainer, and eq. 6's 1.0 diverges)
ann: {trainer: modern, lr_hidden: 0.01}
