# @package _global_
# faithful: the defaults before the study: no random actions while retraining (the study's first `base` row)
retrain: {epsilon: 0.0}
