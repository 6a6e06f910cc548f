# @package _global_
# reward study, point base: the defaults: w0..w7 = -0.02, w8 = -1, w9 = -0.2, time cost 0.3 /s, collision -5, goal +5
