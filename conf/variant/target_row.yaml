# @package _global_
# eq. (7)'s Kohonen step towards h on the TARGET action's row (ann.output_rule: target_row; this
# variant was `kohonen`, which named it "as printed": eq. (7) as printed moves the WINNING row,
# ann.output_rule: winner)
ann: {output_rule: target_row}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
