# @package _global_
# reward study, point w8_-2: goal-distance weight w8 = -2
reward:
  w: [-0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -2.0, -0.2]
