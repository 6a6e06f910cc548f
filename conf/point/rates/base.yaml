# @package _global_
# rates study, point base: the defaults: alpha = 1 / (1 + n) (visits, omega 1, floor 0), gamma 0.9, ann.lr_hidden 1, ann.lr_kohonen 0.01, retrain.lr 0.001
