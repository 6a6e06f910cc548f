# @package _global_
# quantization study, point bearing_edge_0.15: first bearing edge 0.15 rad (9 deg), the second pi/2
quantization:
  bearing_edges: [0.15, 1.5707963267948966]
