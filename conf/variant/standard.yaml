# @package _global_
# faithful: per-input standardised inputs
ann: {input_scaling: standard}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
