# World generation (docs/design.md section 4). Training and unseen worlds draw from disjoint seed
# streams: world i of split k uses numpy's generator seeded with [seed, k, i] (k = 0 train, 1 test, 2 validation).
seed: 0
train:                 # the paper: per environment, one goal and 10 random start points
  n_worlds: 5
  goals_per_world: 1
  starts_per_goal: 10
test:                  # the unseen worlds of the evaluation: read by evaluate and report only
  n_worlds: 100
  goals_per_world: 5
  starts_per_goal: 1
validation:            # every selection (kept Q-table, early stopping, DQN checkpoint, kept retrained
  n_worlds: 20         # weights) is made on these, never on the test worlds
  goals_per_world: 5
  starts_per_goal: 1
generator:
  size: [10.0, 10.0]            # [m] a 10 m square room
  n_obstacles: [10, 16]         # inclusive; most straight start-goal lines are blocked
  shape_mix: {rect: 1.0, circle: 1.0, polygon: 1.0}  # relative weights
  rect_side: [0.4, 2.0]         # [m]
  circle_radius: [0.25, 0.8]    # [m]
  polygon_radius: [0.4, 1.0]    # [m] circumradius of random convex polygons
  polygon_vertices: [3, 7]
  min_start_goal_distance: 4.0  # [m] so that most tasks need to pass obstacles
  start_clearance: 0.15         # [m] beyond the robot radius for generated starts and goals
  max_attempts: 200             # worlds (and points per task) tried before a clear error
limits:                         # the largest world file accepted (qann world validate, qann evaluate --worlds,
  max_obstacles: 20000          # qann world import): one line naming the field and the limit, before any work
  max_polygon_vertices: 256     # vertices of one polygon obstacle
  max_size: 1000.0              # [m] the world's width and height, a circle's radius, a rect's side
  max_tasks: 10000
  max_file_mb: 100.0            # [MB] checked before the file is read
  max_map_pixels: 64000000      # pixels of a ROS map's image (qann world import), checked on its header
structured:                     # the structured test family (qann_pipeline.worlds.structured): scored beside the
  n_worlds: 24                  # test split by evaluate, never trained or selected on; world i from the seed
  tasks_per_world: 3            # stream [seed, 3, i]; every task's straight line is blocked
  kinds: [rooms, corridor, u_trap, wall]  # world i is of kind kinds[i % len(kinds)]
  size: [10.0, 10.0]            # [m]
  wall_thickness: 0.2           # [m]
  door_width: [0.9, 1.4]        # [m] a door's or gap's width
  min_start_goal_distance: 4.0  # [m]
  start_clearance: 0.15         # [m] beyond the robot radius
  max_attempts: 200
  maps: [examples/maps/office.yaml]  # ROS maps added as map_<name> (an office floor: corridor, offices, doors)
  map_tasks: 10                 # tasks sampled on each map
