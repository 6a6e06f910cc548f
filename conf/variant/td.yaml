# @package _global_
# BEYOND THE PAPER: retraining signed by the Q-table's TD error (the table as critic)
retrain: {epsilon: 0.0, signal: td}
