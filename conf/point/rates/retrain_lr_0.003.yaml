# @package _global_
# rates study, point retrain_lr_0.003: retraining rate retrain.lr 0.003
retrain: {lr: 0.003}
