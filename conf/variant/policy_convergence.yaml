# @package _global_
# faithful: the teacher stops when its greedy policy is stable (qlearning.convergence.rule: policy)
qlearning: {convergence: {rule: policy}}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
