# @package _global_
# quantization study, point sonar_edge_0.5: sonar near/far edge 0.5 m (two forward steps)
quantization:
  sonar_edges: [0.5]
