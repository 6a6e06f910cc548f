# @package _global_
# reward study, point sonar_scale_5: sonar weights w0..w7 = -0.1
reward:
  w: [-0.1, -0.1, -0.1, -0.1, -0.1, -0.1, -0.1, -0.1, -1.0, -0.2]
