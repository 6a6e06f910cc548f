# @package _global_
# reward study, point terminal_10: terminal terms collision -10, goal +10
reward: {collision: -10.0, goal: 10.0}
