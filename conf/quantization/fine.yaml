# A finer state: 3 sonar levels, 4 distance levels, 7 signed bearing levels: 3^8 * 4 * 7 = 183,708
# states, far more than the training worlds visit: the case where generalisation should matter.
name: fine
sonar_edges: [0.5, 1.25]
goal_distance_edges: [0.75, 1.5, 3.0]
bearing_edges: [-1.5, -0.6, -0.15, 0.15, 0.6, 1.5]
bearing_signed: true
