# @package _global_
# reward study, point w9_0: bearing weight w9 = 0 (no heading term)
reward:
  w: [-0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -1.0, 0.0]
