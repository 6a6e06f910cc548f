# @package _global_
# The best point of multirun/studies/tune_qann by q_ann_retrained.spl (0.4080), written by `qann sweep-best`:
# ann.a=4 ann.lr_hidden=1.0 ann.lr_kohonen=0.01 retrain.lr=0.001 retrain.epsilon=0.1 +point/reward=base reward.time_cost=0.3 reward.collision=-5.0 reward.goal=5.0
defaults:
- /point/reward: base
- _self_
ann:
  a: 4
  lr_hidden: 1.0
  lr_kohonen: 0.01
retrain:
  lr: 0.001
  epsilon: 0.1
reward:
  time_cost: 0.3
  collision: -5.0
  goal: 5.0
