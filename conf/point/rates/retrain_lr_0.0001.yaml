# @package _global_
# rates study, point retrain_lr_0.0001: retraining rate retrain.lr 0.0001
retrain: {lr: 0.0001}
