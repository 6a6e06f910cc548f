# @package _global_
# reward study, point time_cost_0.6: time cost 0.6 /s
reward: {time_cost: 0.6}
