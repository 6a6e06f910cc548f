# The paper's state with a signed bearing (docs/design.md section 2): 2^8 * 3 * 5 = 3840 states.
# Five levels: big right / small right / ahead / small left / big left.
name: signed
sonar_edges: [0.75]
goal_distance_edges: [1.0, 3.0]
bearing_edges: [-1.5707963267948966, -0.3, 0.3, 1.5707963267948966]
bearing_signed: true
