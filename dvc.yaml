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

  qlearn:
    cmd: python -m qann_pipeline.stages.qlearn
    deps:
      - src/qann_pipeline/stages/qlearn.py
      - src/qann_pipeline/stages/common.py
      - src/qann_pipeline/qlearning.py
      - src/qann_pipeline/quantize.py
      - src/qann_pipeline/reward.py
      - src/qann_pipeline/envs
      - ${paths.train_worlds}
    params:
      - env
      - reward
      - quantization
      - qlearning.seed
      - qlearning.gamma
      - qlearning.episodes
      - qlearning.episodes_per
      - qlearning.order
      - qlearning.max_steps
      - qlearning.alpha
      - qlearning.epsilon
      - qlearning.convergence
      - qlearning.eval_every
      - qlearning.eval_max_steps
      - qlearning.record_last
      - qlearning.init_q
      - qlearning.keep
      - paths.train_worlds
      - paths.qtable
      - paths.metrics
      - paths.plots
    outs:
      - ${paths.qtable}/qtable.npz
    metrics:
      - ${paths.metrics}/qlearn.json:
          cache: false
    plots:
      - ${paths.plots}/qlearn_curve.csv:
          cache: false
          x: episode
          y: return
      - ${paths.plots}/qlearn_greedy.csv:
          cache: false
          x: episode
          y: success_rate

  export_qtable:
    cmd: python -m qann_pipeline.stages.export_qtable
    deps:
      - src/qann_pipeline/stages/export_qtable.py
      - src/qann_pipeline/stages/common.py
      - src/qann_pipeline/export.py
      - src/qann_pipeline/qlearning.py
      - src/qann_pipeline/quantize.py
      - src/qann_pipeline/envs
      - ${paths.qtable}/qtable.npz
      - ${paths.train_worlds}
    params:
      - env
      - qlearning.export
      - paths.train_worlds
      - paths.qtable
      - paths.metrics
    outs:
      - ${paths.qtable}/tables.parquet
      - ${paths.qtable}/samples.parquet
    metrics:
      - ${paths.metrics}/export_qtable.json:
          cache: false

  train_ann:
    cmd: python -m qann_pipeline.stages.train_ann
    deps:
      - src/qann_pipeline/stages/train_ann.py
      - src/qann_pipeline/stages/common.py
      - src/qann_pipeline/ann.py
      - ${paths.qtable}/samples.parquet
      - ${paths.train_worlds}
    params:
      - ann
      - env.sonar
      - env.robot.radius
      - paths.train_worlds
      - paths.qtable
      - paths.models
      - paths.metrics
      - paths.plots
    outs:
      - ${paths.models}/qann.pt
    metrics:
      - ${paths.metrics}/train_ann.json:
          cache: false
    plots:
      - ${paths.plots}/train_ann_curve.csv:
          cache: false
          x: epoch
          y: val_accuracy

  retrain_ann:
    cmd: python -m qann_pipeline.stages.retrain_ann
    deps:
      - src/qann_pipeline/stages/retrain_ann.py
      - src/qann_pipeline/stages/common.py
      - src/qann_pipeline/retrain.py
      - src/qann_pipeline/controllers.py
      - src/qann_pipeline/ann.py
      - src/qann_pipeline/reward.py
      - src/qann_pipeline/envs
      - ${paths.models}/qann.pt
      - ${paths.train_worlds}
    params:
      - env
      - reward
      - retrain
      - paths.train_worlds
      - paths.models
      - paths.metrics
      - paths.plots
    outs:
      - ${paths.models}/qann_retrained.pt
    metrics:
      - ${paths.metrics}/retrain_ann.json:
          cache: false
    plots:
      - ${paths.plots}/retrain_ann_curve.csv:
          cache: false
          x: episode
          y: return
      - ${paths.plots}/retrain_ann_evals.csv:
          cache: false
          x: episode
          y: success_rate

  train_dqn:
    cmd: python -m qann_pipeline.stages.train_dqn
    deps:
      - src/qann_pipeline/stages/train_dqn.py
      - src/qann_pipeline/stages/common.py
      - src/qann_pipeline/dqn.py
      - src/qann_pipeline/reward.py
      - src/qann_pipeline/envs
      - ${paths.train_worlds}
    params:
      - env
      - reward
      - dqn
      - paths.train_worlds
      - paths.models
      - paths.metrics
      - paths.plots
    outs:
      - ${paths.models}/dqn.zip
    metrics:
      - ${paths.metrics}/train_dqn.json:
          cache: false
    plots:
      - ${paths.plots}/train_dqn_curve.csv:
          cache: false
          x: timestep
          y: success_rate

  evaluate:
    cmd: python -m qann_pipeline.stages.evaluate
    deps:
      - src/qann_pipeline/stages/evaluate.py
      - src/qann_pipeline/stages/common.py
      - src/qann_pipeline/evaluation.py
      - src/qann_pipeline/metrics.py
      - src/qann_pipeline/controllers.py
      - src/qann_pipeline/dqn.py
      - src/qann_pipeline/ann.py
      - src/qann_pipeline/qlearning.py
      - src/qann_pipeline/planners.py
      - src/qann_pipeline/envs
      - ${paths.unseen_worlds}
      - ${paths.qtable}/qtable.npz
      - ${paths.models}/qann.pt
      - ${paths.models}/qann_retrained.pt
      - ${paths.models}/dqn.zip
    params:
      - env
      - reward
      - evaluate
      - paths.unseen_worlds
      - paths.qtable
      - paths.models
      - paths.eval
      - paths.metrics
    outs:
      - ${paths.eval}/episodes.csv:
          cache: false
      - ${paths.eval}/trajectories.csv:
          cache: false
    metrics:
      - ${paths.metrics}/evaluate.json:
          cache: false

  report:
    cmd: python -m qann_pipeline.stages.report
    deps:
      - src/qann_pipeline/stages/report.py
      - src/qann_pipeline/report.py
      - src/qann_pipeline/render.py
      - ${paths.metrics}/generate_worlds.json
      - ${paths.metrics}/qlearn.json
      - ${paths.metrics}/train_ann.json
      - ${paths.metrics}/retrain_ann.json
      - ${paths.metrics}/train_dqn.json
      - ${paths.metrics}/evaluate.json
      - ${paths.plots}
      - ${paths.eval}/trajectories.csv
      - ${paths.unseen_worlds}
    params:
      - quantization.name
      - reward
      - qlearning.gamma
      - qlearning.episodes
      - qlearning.max_steps
      - ann.a
      - ann.trainer
      - ann.lr_hidden
      - ann.lr_kohonen
      - retrain.episodes
      - retrain.lr
      - retrain.hidden
      - dqn.total_timesteps
      - evaluate.max_steps
      - paths
    outs:
      - ${paths.reports}/report.md:
          cache: false
      - ${paths.reports}/figures:
          cache: false
