# @package _global_
# reward study, point sonar_scale_0: sonar weights w0..w7 = 0 (no obstacle term)
reward:
  w: [-0.0, -0.0, -0.0, -0.0, -0.0, -0.0, -0.0, -0.0, -1.0, -0.2]
