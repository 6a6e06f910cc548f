# @package _global_
# faithful: explore, log-range sonar inputs and a = 10
ann: {a: 10, input_scaling: log_sonar}
retrain: {epsilon: 0.1}
