# @package _global_
# The most literal reading of the paper, where our default reads it otherwise (README, "Choices beyond the
# paper"): the paper's reward (eq. 4-5 alone: no terminal or time terms), the ANN trained on "the
# state-action pairs in the Q table" (one row per visited state) with eq. (6)'s rate 0.01 as printed, and
# retraining signed by R_t ("if the signal R_t is positive") without exploration. `qann params experiment=paper_literal`,
# `dvc exp run -S experiment=paper_literal`.
defaults:
  - override /reward: paper
ann:
  samples: states
  lr_hidden: 0.01
retrain:
  signal: R
  epsilon: 0.0   # no exploration: the paper names none
