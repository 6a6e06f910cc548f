# @package _global_
# quantization study, point bearing_edge_0.6: first bearing edge 0.6 rad (34 deg), the second pi/2
quantization:
  bearing_edges: [0.6, 1.5707963267948966]
