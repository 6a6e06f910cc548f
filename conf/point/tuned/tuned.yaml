# @package _global_
# tuned study, point tuned: the best points of the two tuning studies (conf/tuned/qann.yaml from tune_qann,
# conf/tuned/dqn.yaml from tune_dqn; their keys do not overlap)
defaults:
  - /tuned/qann
  - /tuned/dqn
  - _self_
