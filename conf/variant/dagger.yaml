# @package _global_
# BEYOND THE PAPER: three DAgger rounds (the network drives, the table relabels)
ann: {dagger: {rounds: 3}}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
