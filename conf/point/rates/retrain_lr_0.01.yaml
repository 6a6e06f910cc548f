# @package _global_
# rates study, point retrain_lr_0.01: retraining rate retrain.lr 0.01
retrain: {lr: 0.01}
