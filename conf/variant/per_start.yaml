# @package _global_
# faithful: 1000 Q-learning episodes per start point (qlearning.episodes_per: start), 10 times the budget
qlearning: {episodes_per: start}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
