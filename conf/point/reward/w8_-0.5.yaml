# @package _global_
# reward study, point w8_-0.5: goal-distance weight w8 = -0.5
reward:
  w: [-0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.02, -0.5, -0.2]
