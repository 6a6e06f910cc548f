# @package _global_
# faithful: eq. (7) as printed: the target action's row moves towards h only (ann.output_rule: kohonen)
ann: {output_rule: kohonen}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
