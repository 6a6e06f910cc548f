# @package _global_
# quantization study, point goal_edges_1.5_4.5: goal-distance edges 1.5 and 4.5 m
quantization:
  goal_distance_edges: [1.5, 4.5]
