# @package _global_
# the most literal reading (conf/experiment/paper_literal.yaml)
defaults:
  - override /experiment: paper_literal
