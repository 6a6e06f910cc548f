# @package _global_
# faithful: the fine quantization (183,708 states): where generalisation can matter
defaults:
  - override /quantization: fine
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
