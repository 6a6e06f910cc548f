# @package _global_
# reward study, point sonar_scale_0.5: sonar weights w0..w7 = -0.01
reward:
  w: [-0.01, -0.01, -0.01, -0.01, -0.01, -0.01, -0.01, -0.01, -1.0, -0.2]
