# Stages of the Q-ANN pipeline (docs/design.md section 3), in the order of qann_pipeline.core.paths.STAGES.
# Every path comes from params.yaml (`paths`, composed from conf/paths/default.yaml): no file name
# is typed here. Each stage lists the project modules its entry imports, transitively (a test,
# tests/test_dvc_deps.py, derives them from the code and fails on a missing one), and only the
# params it reads. Every learner is trained once per training seed (`seeds`), the seeds of a stage
# on `jobs` joblib processes, each seed in its own seed_<s>/ of the stage's folder. Only evaluate
# and report read the test worlds. ``paths`` is not a stage's param (but check_config's, which validates it):
# every file a stage reads or writes is one of its deps or outs, whose resolved paths dvc.lock records.
# Wall times go to ${paths.timings}/<stage>.json (logs/timings/), which is not an output: an
# identical rerun gives the same bytes in every output, so dvc.lock and git stay unchanged.
stages:
  check_config:  # every section validated before any stage runs: one line naming a bad key
    cmd: python -m qann_pipeline.stages.check_config
    deps:
      - src/qann_pipeline/stages/check_config.py
      - src/qann_pipeline  # it imports every section's module; its output is the same for every valid config
      - params.yaml  # the whole file, so that `paths` (validated here, but not a parameter) is no params column
    params:
      - env
      - reward
      - worlds
      - quantization
      - qlearning
      - ann
      - retrain
      - dqn
      - baselines
      - evaluate
      - seeds
      - jobs
      - sweep
    outs:
      - ${paths.metrics}/check_config.json:
          cache: false
  generate_worlds:
    cmd: python -m qann_pipeline.stages.generate_worlds
    deps:
      - ${paths.metrics}/check_config.json
      - src/qann_pipeline/stages/generate_worlds.py
      - src/qann_pipeline/__init__.py
      - src/qann_pipeline/core
      - src/qann_pipeline/envs
      - src/qann_pipeline/worlds
      - src/qann_pipeline/stages/__init__.py
      - src/qann_pipeline/stages/common.py
      - examples/maps  # the ROS maps of worlds.structured.maps
    params:
      - worlds
      - env.robot.radius
    outs:
      - ${paths.train_worlds}
      - ${paths.test_worlds}
      - ${paths.validation_worlds}
      - ${paths.structured_worlds}
      - ${paths.metrics}/generate_worlds.json:
          cache: false

  qlearn:
    foreach: ${arms}  # once per arm (conf/arm/): its overlay applied, its folders
    do:
      cmd: python -m qann_pipeline.stages.qlearn --arm ${key}
      deps:
        - src/qann_pipeline/stages/qlearn.py
        - src/qann_pipeline/__init__.py
        - src/qann_pipeline/core
        - src/qann_pipeline/envs
        - src/qann_pipeline/learners/__init__.py
        - src/qann_pipeline/learners/ann_forward.py
        - src/qann_pipeline/learners/controllers.py
        - src/qann_pipeline/learners/qlearning.py
        - src/qann_pipeline/learners/qlearning_loop.py
        - src/qann_pipeline/learners/qtable.py
        - src/qann_pipeline/learners/quantize.py
        - src/qann_pipeline/worlds
        - src/qann_pipeline/stages/__init__.py
        - src/qann_pipeline/stages/common.py
        - ${paths.train_worlds}
        - ${paths.validation_worlds}
      params:
        - arms.${key}
        - seeds
        - env
        - reward
        - quantization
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
      outs:
        - ${paths.arms}/${key}/qtable
        - ${paths.arm_reports}/${key}/metrics/qlearn.json:
            cache: false
        - ${paths.arm_reports}/${key}/plots/qlearn_curve.csv:  # per episode (the report's figure); its windows are the plot
            cache: false
      metrics:  # the means over seeds that `dvc exp show` and `dvc metrics diff` compare
        - ${paths.arm_reports}/${key}/summaries/qlearn.json:
            cache: false
      plots:
        - ${paths.arm_reports}/${key}/plots/qlearn_windows.csv:
            cache: false
            x: episode
            y: return
            template: seeds
            title: "Q-learning, ${key} arm: return per training episode (mean of 100 episodes)"
            x_label: "training episode"
            y_label: "episode return (sum of eq. (4)-(5) rewards)"
        - ${paths.arm_reports}/${key}/plots/qlearn_greedy.csv:
            cache: false
            x: episode
            y: success_rate
            template: seeds
            title: "Q-learning, ${key} arm: the greedy table on the validation tasks"
            x_label: "training episode"
            y_label: "validation success rate (0-1)"

  export_qtable:
    foreach: ${arms}  # once per arm (conf/arm/): its overlay applied, its folders
    do:
      cmd: python -m qann_pipeline.stages.export_qtable --arm ${key}
      deps:
        - src/qann_pipeline/stages/export_qtable.py
        - src/qann_pipeline/__init__.py
        - src/qann_pipeline/core
        - src/qann_pipeline/envs
        - src/qann_pipeline/learners/__init__.py
        - src/qann_pipeline/learners/ann_forward.py
        - src/qann_pipeline/learners/controllers.py
        - src/qann_pipeline/learners/export.py
        - src/qann_pipeline/learners/qlearning.py
        - src/qann_pipeline/learners/qlearning_loop.py
        - src/qann_pipeline/learners/qtable.py
        - src/qann_pipeline/learners/quantize.py
        - src/qann_pipeline/worlds
        - src/qann_pipeline/stages/__init__.py
        - src/qann_pipeline/stages/common.py
        - ${paths.arms}/${key}/qtable
        - ${paths.train_worlds}
        - ${paths.validation_worlds}
      params:
        - arms.${key}
        - seeds
        - env
        - qlearning.export
      outs:
        - ${paths.arms}/${key}/export
        - ${paths.arm_reports}/${key}/metrics/export_qtable.json:
            cache: false

  train_ann:
    foreach: ${arms}  # once per arm (conf/arm/): its overlay applied, its folders
    do:
      cmd: python -m qann_pipeline.stages.train_ann --arm ${key}
      deps:
        - src/qann_pipeline/stages/train_ann.py
        - src/qann_pipeline/__init__.py
        - src/qann_pipeline/core
        - src/qann_pipeline/envs
        - src/qann_pipeline/learners/__init__.py
        - src/qann_pipeline/learners/ann.py
        - src/qann_pipeline/learners/ann_data.py
        - src/qann_pipeline/learners/ann_forward.py
        - src/qann_pipeline/learners/ann_rules.py
        - src/qann_pipeline/learners/controllers.py
        - src/qann_pipeline/learners/export.py
        - src/qann_pipeline/learners/qlearning.py
        - src/qann_pipeline/learners/qlearning_loop.py
        - src/qann_pipeline/learners/qtable.py
        - src/qann_pipeline/learners/quantize.py
        - src/qann_pipeline/worlds
        - src/qann_pipeline/stages/__init__.py
        - src/qann_pipeline/stages/common.py
        - ${paths.arms}/${key}/export
        - ${paths.arms}/${key}/qtable
        - ${paths.train_worlds}
      params:
        - arms.${key}
        - seeds
        - ann
        - env
        - qlearning.export
      outs:
        - ${paths.arms}/${key}/models/qann
        - ${paths.arm_reports}/${key}/metrics/train_ann.json:
            cache: false
      metrics:  # the means over seeds that `dvc exp show` and `dvc metrics diff` compare
        - ${paths.arm_reports}/${key}/summaries/train_ann.json:
            cache: false
      plots:
        - ${paths.arm_reports}/${key}/plots/train_ann_curve.csv:
            cache: false
            x: epoch
            y: val_accuracy
            template: seeds
            title: "Q-ANN supervised training, ${key} arm: copy accuracy on the validation samples"
            x_label: "epoch (of each DAgger round)"
            y_label: "validation accuracy (0-1, share of the table's actions)"

  retrain_ann:
    foreach: ${arms}  # once per arm (conf/arm/): its overlay applied, its folders
    do:
      cmd: python -m qann_pipeline.stages.retrain_ann --arm ${key}
      deps:
        - src/qann_pipeline/stages/retrain_ann.py
        - src/qann_pipeline/__init__.py
        - src/qann_pipeline/core
        - src/qann_pipeline/envs
        - src/qann_pipeline/learners/__init__.py
        - src/qann_pipeline/learners/ann.py
        - src/qann_pipeline/learners/ann_forward.py
        - src/qann_pipeline/learners/ann_rules.py
        - src/qann_pipeline/learners/controllers.py
        - src/qann_pipeline/learners/export.py
        - src/qann_pipeline/learners/qlearning.py
        - src/qann_pipeline/learners/qlearning_loop.py
        - src/qann_pipeline/learners/qtable.py
        - src/qann_pipeline/learners/quantize.py
        - src/qann_pipeline/learners/retrain.py
        - src/qann_pipeline/learners/retrain_loop.py
        - src/qann_pipeline/worlds
        - src/qann_pipeline/stages/__init__.py
        - src/qann_pipeline/stages/common.py
        - ${paths.arms}/${key}/models/qann
        - ${paths.arms}/${key}/qtable
        - ${paths.train_worlds}
        - ${paths.validation_worlds}
      params:
        - arms.${key}
        - seeds
        - env
        - reward
        - retrain
        - qlearning.gamma
      outs:
        - ${paths.arms}/${key}/models/qann_retrained
        - ${paths.arm_reports}/${key}/metrics/retrain_ann.json:
            cache: false
      metrics:  # the means over seeds that `dvc exp show` and `dvc metrics diff` compare
        - ${paths.arm_reports}/${key}/summaries/retrain_ann.json:
            cache: false
      plots:
        - ${paths.arm_reports}/${key}/plots/retrain_ann_curve.csv:
            cache: false
            x: episode
            y: return
            template: seeds
            title: "Q-ANN retraining, ${key} arm: return per retraining episode"
            x_label: "retraining episode"
            y_label: "episode return (sum of eq. (4)-(5) rewards)"
        - ${paths.arm_reports}/${key}/plots/retrain_ann_evals.csv:
            cache: false
            x: steps
            y: success_rate
            template: seeds
            title: "Q-ANN retraining, ${key} arm: validation evaluations"
            x_label: "retraining env steps"
            y_label: "validation success rate (0-1)"

  ann_only:
    foreach: ${arms}  # once per arm (conf/arm/): its overlay applied, its folders
    do:
      cmd: python -m qann_pipeline.stages.ann_only --arm ${key}
      deps:
        - src/qann_pipeline/stages/ann_only.py
        - src/qann_pipeline/__init__.py
        - src/qann_pipeline/core
        - src/qann_pipeline/envs
        - src/qann_pipeline/learners/__init__.py
        - src/qann_pipeline/learners/ann.py
        - src/qann_pipeline/learners/ann_forward.py
        - src/qann_pipeline/learners/ann_rules.py
        - src/qann_pipeline/learners/controllers.py
        - src/qann_pipeline/learners/qlearning_loop.py
        - src/qann_pipeline/learners/quantize.py
        - src/qann_pipeline/learners/retrain.py
        - src/qann_pipeline/learners/retrain_loop.py
        - src/qann_pipeline/worlds
        - src/qann_pipeline/stages/__init__.py
        - src/qann_pipeline/stages/common.py
        - ${paths.train_worlds}
        - ${paths.validation_worlds}
        - ${paths.arm_reports}/${key}/metrics/qlearn.json
        - ${paths.arm_reports}/${key}/metrics/retrain_ann.json
      params:
        - arms.${key}
        - seeds
        - env
        - reward
        - ann
        - retrain
      outs:
        - ${paths.arms}/${key}/models/ann_only
        - ${paths.arm_reports}/${key}/metrics/ann_only.json:
            cache: false
      metrics:  # the means over seeds that `dvc exp show` and `dvc metrics diff` compare
        - ${paths.arm_reports}/${key}/summaries/ann_only.json:
            cache: false
      plots:
        - ${paths.arm_reports}/${key}/plots/ann_only_evals.csv:
            cache: false
            x: steps
            y: success_rate
            template: seeds
            title: "ANN-only, ${key} arm: validation evaluations"
            x_label: "env steps"
            y_label: "validation success rate (0-1)"

  train_dqn:
    cmd: python -m qann_pipeline.stages.train_dqn
    deps:
      - src/qann_pipeline/stages/train_dqn.py
      - src/qann_pipeline/__init__.py
      - src/qann_pipeline/core
      - src/qann_pipeline/envs
      - src/qann_pipeline/learners/__init__.py
      - src/qann_pipeline/learners/ann_forward.py
      - src/qann_pipeline/learners/controllers.py
      - src/qann_pipeline/learners/dqn.py
      - src/qann_pipeline/learners/sb3_env.py
      - src/qann_pipeline/worlds
      - src/qann_pipeline/stages/__init__.py
      - src/qann_pipeline/stages/common.py
      - ${paths.train_worlds}
      - ${paths.validation_worlds}
    params:
      - seeds
      - env
      - reward
      - dqn
    outs:
      - ${paths.dqn_dir}
      - ${paths.metrics}/train_dqn.json:
          cache: false
    metrics:  # the means over seeds that `dvc exp show` and `dvc metrics diff` compare
      - ${paths.summaries}/train_dqn.json:
          cache: false
    plots:
      - ${paths.train_dqn_curve}:
          cache: false
          x: timestep
          y: success_rate
          template: seeds
          title: "DQN (stable-baselines3): validation evaluations"
          x_label: "env steps"
          y_label: "validation success rate (0-1)"

  train_baseline:
    foreach: ${baselines}  # once per further SB3 baseline (conf/baseline/; none by default: experiment=baselines)
    do:
      cmd: python -m qann_pipeline.stages.train_baseline --baseline ${key}
      deps:
        - src/qann_pipeline/stages/train_baseline.py
        - src/qann_pipeline/__init__.py
        - src/qann_pipeline/core
        - src/qann_pipeline/envs
        - src/qann_pipeline/learners/__init__.py
        - src/qann_pipeline/learners/ann_forward.py
        - src/qann_pipeline/learners/baselines.py
        - src/qann_pipeline/learners/controllers.py
        - src/qann_pipeline/learners/dqn.py
        - src/qann_pipeline/learners/sb3_env.py
        - src/qann_pipeline/learners/sb3_models.py
        - src/qann_pipeline/worlds
        - src/qann_pipeline/stages/__init__.py
        - src/qann_pipeline/stages/common.py
        - ${paths.train_worlds}
        - ${paths.validation_worlds}
      params:
        - baselines.${key}
        - seeds
        - env
        - reward
      outs:
        - ${paths.models}/${key}
        - ${paths.baseline_reports}/${key}/metrics/train_baseline.json:
            cache: false
      metrics:
        - ${paths.baseline_reports}/${key}/summaries/train_baseline.json:
            cache: false
      plots:
        - ${paths.baseline_reports}/${key}/plots/train_baseline_curve.csv:
            cache: false
            x: timestep
            y: success_rate
            template: seeds
            title: "Baseline ${key} (stable-baselines3): validation evaluations"
            x_label: "env steps"
            y_label: "validation success rate (0-1)"

  evaluate:
    cmd: python -m qann_pipeline.stages.evaluate
    deps:
      - src/qann_pipeline/stages/evaluate.py
      - src/qann_pipeline/__init__.py
      - src/qann_pipeline/core
      - src/qann_pipeline/envs
      - src/qann_pipeline/evaluation/__init__.py
      - src/qann_pipeline/evaluation/evaluation.py
      - src/qann_pipeline/evaluation/methods.py
      - src/qann_pipeline/evaluation/metrics.py
      - src/qann_pipeline/learners/__init__.py
      - src/qann_pipeline/learners/ann.py
      - src/qann_pipeline/learners/ann_forward.py
      - src/qann_pipeline/learners/ann_rules.py
      - src/qann_pipeline/learners/baselines.py
      - src/qann_pipeline/learners/controllers.py
      - src/qann_pipeline/learners/dqn.py
      - src/qann_pipeline/learners/qtable.py
      - src/qann_pipeline/learners/quantize.py
      - src/qann_pipeline/learners/sb3_env.py
      - src/qann_pipeline/learners/sb3_models.py
      - src/qann_pipeline/worlds
      - src/qann_pipeline/stages/__init__.py
      - src/qann_pipeline/stages/common.py
      - ${paths.test_worlds}
      - ${paths.structured_worlds}
      - ${paths.arms}
      - ${paths.models}  # the DQN (paths.dqn_dir) and every further baseline
    params:
      - arms
      - baselines
      - primary_arm
      - seeds
      - env
      - reward
      - evaluate
    outs:
      - ${paths.episodes}:
          cache: false
      - ${paths.trajectories}:
          cache: false
      - ${paths.robustness}:
          cache: false
      - ${paths.families}:
          cache: false
      - ${paths.metrics}/evaluate.json:
          cache: false

  report:
    cmd: python -m qann_pipeline.stages.report
    deps:
      - src/qann_pipeline/stages/report.py
      - src/qann_pipeline/__init__.py
      - src/qann_pipeline/core
      - src/qann_pipeline/envs
      - src/qann_pipeline/evaluation/__init__.py
      - src/qann_pipeline/evaluation/claims.py
      - src/qann_pipeline/evaluation/evaluation.py
      - src/qann_pipeline/evaluation/methods.py
      - src/qann_pipeline/evaluation/metrics.py
      - src/qann_pipeline/learners/__init__.py
      - src/qann_pipeline/learners/ann.py
      - src/qann_pipeline/learners/ann_forward.py
      - src/qann_pipeline/learners/ann_rules.py
      - src/qann_pipeline/learners/baselines.py
      - src/qann_pipeline/learners/controllers.py
      - src/qann_pipeline/learners/dqn.py
      - src/qann_pipeline/learners/qlearning.py
      - src/qann_pipeline/learners/qlearning_loop.py
      - src/qann_pipeline/learners/qtable.py
      - src/qann_pipeline/learners/quantize.py
      - src/qann_pipeline/learners/retrain.py
      - src/qann_pipeline/learners/retrain_loop.py
      - src/qann_pipeline/learners/sb3_env.py
      - src/qann_pipeline/learners/sb3_models.py
      - src/qann_pipeline/pipeline/__init__.py
      - src/qann_pipeline/pipeline/settings.py
      - src/qann_pipeline/reporting/__init__.py
      - src/qann_pipeline/reporting/report.py
      - src/qann_pipeline/worlds
      - src/qann_pipeline/stages/__init__.py
      - src/qann_pipeline/stages/common.py
      - ${paths.metrics}/generate_worlds.json
      - ${paths.metrics}/train_dqn.json
      - ${paths.metrics}/evaluate.json
      - ${paths.arm_reports}
      - ${paths.train_dqn_curve}
      - ${paths.trajectories}
      - ${paths.families}
      - ${paths.test_worlds}
      - ${paths.structured_worlds}
    params:
      - arms
      - baselines
      - primary_arm
      - power
      - seeds
      - quantization.name
      - env.sonar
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
      - dqn.hyperparams
      - evaluate.max_steps
    outs:
      - ${paths.report}:
          cache: false
    plots:
      - ${paths.figures}:  # the report's PNGs, as image plots (dvc plots diff shows them side by side)
          cache: false
      - ${paths.learning_speed}:
          cache: false
          x: steps
          y: mean
          template: methods
          title: "Learning speed: test success against the training env steps each method used"
          x_label: "training env steps (per seed)"
          y_label: "test success rate (0-1, mean over seeds)"
    metrics:
      - ${paths.headline}:
          cache: false
