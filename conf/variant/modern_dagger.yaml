# @package _global_
# BEYOND THE PAPER: the modern trainer, then three DAgger rounds
ann: {trainer: modern, lr_hidden: 0.01, dagger: {rounds: 3}}
retrain: {epsilon: 0.0}   # on the pre-study defaults (no exploration), as the study ran it
