# @package _global_
# faithful: explore (10 % random actions while retraining) with log-range sonar inputs
ann: {input_scaling: log_sonar}
retrain: {epsilon: 0.1}
