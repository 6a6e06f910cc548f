# @package _global_
# rates study, point retrain_lr_0.0003: retraining rate retrain.lr 0.0003
retrain: {lr: 0.0003}
