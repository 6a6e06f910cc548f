# The paper's coarse state (section IV.A): 2^8 * 3 * 3 = 2304 states.
name: paper
sonar_edges: [0.75]              # [m] near < 0.75 m <= far: three forward steps of 0.25 m
goal_distance_edges: [1.0, 3.0]  # [m] very near / near / far
bearing_edges: [0.3, 1.5707963267948966]  # [rad] |theta_rg|: very small (< 17 deg) / small (< 90 deg) / big (behind)
bearing_signed: false            # the paper's levels carry no sign
