# @package _global_
# faithful: standardised inputs and sharper competitive scores (beta = 20)
ann: {input_scaling: standard, score_scale: 20.0}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
