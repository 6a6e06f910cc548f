# @package _global_
# quantization study, point sonar_edge_1.0: sonar near/far edge 1.0 m
quantization:
  sonar_edges: [1.0]
