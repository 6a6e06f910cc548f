# @package _global_
# reward study, point terminal_2: terminal terms collision -2, goal +2
reward: {collision: -2.0, goal: 2.0}
