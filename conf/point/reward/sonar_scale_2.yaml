# @package _global_
# reward study, point sonar_scale_2: sonar weights w0..w7 = -0.04
reward:
  w: [-0.04, -0.04, -0.04, -0.04, -0.04, -0.04, -0.04, -0.04, -1.0, -0.2]
