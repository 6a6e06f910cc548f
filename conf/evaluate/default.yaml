# Evaluation on the unseen worlds (docs/design.md section 5).
methods: [q_only, q_ann, q_ann_retrained, ann_only, dqn, straight_to_goal, bug2, random]
max_steps: 500            # per episode, as in training; then a time-out
bootstrap_samples: 2000   # resamples of worlds for the 95 % intervals
seed: 0                   # seeds the bootstrap and the random method
trajectory_worlds: 3      # the first 3 unseen worlds keep every method's path for the figures
on_invalid_world: skip    # qann evaluate on a user's files: skip (report) or refuse invalid ones
split: test               # the worlds evaluated: test (the pipeline) or validation (studies, conf/study/: the
                          # test worlds stay unseen while variants are chosen); dvc.yaml reads the test worlds
families: [structured]  # the other test families scored beside the test split, same statistics (worlds.structured;
                        # never trained or selected on); on the test split only. [] for none
straight_to_goal:
  near: 0.5               # [m] a front sonar (within 30 deg) nearer than this: turn away
  bearing_tolerance: 0.3  # [rad] turn towards the goal beyond this (the paper preset's bearing edge)
bug2:                     # Bug2 (Lumelsky and Stepanov 1987) on the same sonars, actions and stop rule
  near: 0.45              # [m] a front sonar (#3, #4; #2, #5 at 0.8 x this) nearer than this: a hit
  follow_distance: 0.5    # [m] following: the wall-side diagonal (#1 or #6) nearer than 0.9 x this: turn away
  lost_distance: 0.9      # [m] both wall-side sonars beyond this: the wall is lost (a convex corner), turn to it
  heading_tolerance: 0.4  # [rad] towards the goal: turn beyond this bearing
  mline_tolerance: 0.15   # [m] within this of the start-goal line (or crossing it) counts as meeting it
  leave_margin: 0.3       # [m] leave the boundary only this much closer to the goal than the hit point
  min_follow_steps: 3     # steps on the boundary before it may leave
perturbations:            # the robustness table: every method again under each sensor perturbation
  - {noise_std: 0.02}     # [m] Gaussian noise on each reading (replaces env.sonar.noise_std)
  - {noise_std: 0.05}
  - {noise_std: 0.1}
  - {dropout: 0.1}        # each reading lost (reads max range) with probability 0.1
