# @package _global_
# quantization study, point sonar_edge_1.5: sonar near/far edge 1.5 m
quantization:
  sonar_edges: [1.5]
