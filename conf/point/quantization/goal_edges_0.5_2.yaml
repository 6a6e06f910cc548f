# @package _global_
# quantization study, point goal_edges_0.5_2: goal-distance edges 0.5 and 2 m
quantization:
  goal_distance_edges: [0.5, 2.0]
