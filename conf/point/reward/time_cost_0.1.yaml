# @package _global_
# reward study, point time_cost_0.1: time cost 0.1 /s
reward: {time_cost: 0.1}
