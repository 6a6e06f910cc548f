# @package _global_
# reward study, point w9_-0.5: bearing weight w9 = -0.5
reward:
  w: [-0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -1.0, -0.5]
