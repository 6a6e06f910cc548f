# The simulated Pioneer 3 (docs/design.md section 1). Units: m, s, rad, deg where named *_deg.
robot:
  radius: 0.25          # [m] Pioneer 3 body radius; the sonars sit on this rim
  max_speed: 1.0        # [m/s] p3dx limit in MobileSim; every action's |v| must respect it
  max_turn_rate: 1.74   # [rad/s] p3dx limit; every action's |omega| must respect it
sonar:
  angles_deg: [90.0, 50.0, 30.0, 10.0, -10.0, -30.0, -50.0, -90.0]  # ARIA order, #0 left ... #7 right
  min_range: 0.1        # [m] Pioneer sonar range
  max_range: 5.0        # [m]
  cone_deg: 30.0        # [deg] beam opening
  model: cone           # cone: the exact nearest point of any obstacle inside the cone; ray: ray casts
  rays_per_cone: 1      # model ray only. 1: one ray per sonar; k > 1: k rays across the cone, nearest hit wins
  noise_std: 0.0        # [m] Gaussian reading noise (0: noise-free, as the paper's simulator)
  dropout: 0.0          # probability that a reading is lost and reads max_range (0: never)
# (v [m/s], omega [rad/s], duration [s]) per action. forward moves 0.25 m, one robot radius, so a
# step is small against the 0.3 m goal radius and the 0.5 m sonar "near" scale; left/right turn
# 45 deg on a short arc (pure rotations would leave d_rg unchanged and give eq. (5) no signal
# of progress); rotate turns 180 deg in place (the paper's m_o replaces a backward move).
actions:
  forward: {v: 0.5, omega: 0.0, duration: 0.5}
  left: {v: 0.15, omega: 1.5707963267948966, duration: 0.5}
  right: {v: 0.15, omega: -1.5707963267948966, duration: 0.5}
  rotate: {v: 0.0, omega: 1.5707963267948966, duration: 2.0}
  stop: {v: 0.0, omega: 0.0, duration: 0.5}
goal_radius: 0.3        # [m] the stop rule: d_rg below this is success
max_steps: 500          # truncation; an optimal path here is ~20-60 steps, so 500 only cuts loops
max_chord_angle: 0.2    # [rad] arcs are swept as chords of at most this turn (collision check)
