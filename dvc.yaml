# Stages of the Q-ANN pipeline (DESIGN.md section 3). Paths come from params.yaml (`paths`),
# itself composed from conf/. Each stage lists its own module and only the params it reads.
stages:
  generate_worlds:
    cmd: python -m qann_pipeline.stages.generate_worlds
    deps:
      - src/qann_pipeline/stages/generate_worlds.py
      - src/qann_pipeline/stages/common.py
      - src/qann_pipeline/worlds.py
      - src/qann_pipeline/planners.py
      - src/qann_pipeline/geometry.py
    params:
      - worlds
      - env.robot.radius
      - paths.train_worlds
      - paths.unseen_worlds
      - paths.metrics
    outs:
      - ${paths.train_worlds}
      - ${paths.unseen_worlds}
    metrics:
      - ${paths.metrics}/generate_worlds.json:
          cache: false
