# @package _global_
# faithful: log-range sonar inputs (the 0.75 m edge at 0.46 instead of 0.13)
ann: {input_scaling: log_sonar}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
