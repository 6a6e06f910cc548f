# @package _global_
# quantization study, point base: the defaults (paper preset: sonar edge 0.75 m, goal edges 1 and 3 m, bearing edges 0.3 and pi/2)
