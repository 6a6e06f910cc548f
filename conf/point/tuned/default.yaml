# @package _global_
# tuned study, point default: the defaults (conf/), as dvc repro runs them
