# Where each stage reads and writes, relative to the repository root (or a sweep job's folder).
# This is the only place that names a file: dvc.yaml takes its deps and outs from these keys
# (${paths.*}) and the code reads them through qann_pipeline.core.paths.Paths.
# Folders
train_worlds: data/worlds/train
test_worlds: data/worlds/test
validation_worlds: data/worlds/validation
structured_worlds: data/worlds/structured   # the structured test family: generated rooms, corridors, U-traps,
                                            # walls, and the example ROS map (never trained or selected on)
# each learner's stage writes one folder, with one subfolder per training seed (seed_<s>/)
qtable_dir: data/qtable
export_dir: data/export
qann_dir: data/models/qann
qann_retrained_dir: data/models/qann_retrained
ann_only_dir: data/models/ann_only
dqn_dir: data/models/dqn
models: data/models            # dqn_dir's folder, and each further baseline's (conf/baseline/):
                              # data/models/<name>/seed_<s>/<name>.zip
arms: data/arms                # the paper's arms: each arm's Q-ANN chain in <arm>/, laid out as data/ is
                              # (data/arms/faithful/qtable/seed_0/qtable.npz)
reports: reports
metrics: reports/metrics          # one JSON per stage (committed)
summaries: reports/summaries      # per learner stage, a few means over seeds: the stage metrics DVC sees
headline: reports/headline        # one JSON per method: what `dvc metrics show` shows
timings: logs/timings             # wall times per stage (<stage>.json; an arm's in arms/<arm>/, a baseline's in
                                  # baselines/<name>/): local logs, neither DVC outputs nor committed, so that an
                                  # identical rerun leaves dvc.lock and git unchanged
plots: reports/plots
eval: reports/eval
families: reports/eval/families   # evaluate on the structured family (structured/episodes.csv) and the
                                  # difficulty metrics of every test task (difficulty.csv)
arm_reports: reports/arms        # each arm's stage metrics and curves: <arm>/metrics, <arm>/plots
baseline_reports: reports/baselines  # each further baseline's: <name>/metrics, <name>/plots
figures: ${.reports}/figures
# Files. A training seed's file lives in its folder's seed_<s>/ (data/qtable/seed_0/qtable.npz);
# a user's folder of models (qann evaluate --models DIR) holds them under these names.
qtable: ${.qtable_dir}/qtable.npz
tables: ${.export_dir}/tables.parquet
samples: ${.export_dir}/samples.parquet
validation_samples: ${.export_dir}/validation_samples.parquet
qann: ${.qann_dir}/qann.pt
qann_retrained: ${.qann_retrained_dir}/qann_retrained.pt
ann_only: ${.ann_only_dir}/ann_only.pt
dqn: ${.dqn_dir}/dqn.zip
episodes: ${.eval}/episodes.csv
trajectories: ${.eval}/trajectories.csv
robustness: ${.eval}/robustness.csv
report: ${.reports}/report.md
qlearn_curve: ${.plots}/qlearn_curve.csv
qlearn_windows: ${.plots}/qlearn_windows.csv   # qlearn_curve as means over 100-episode windows: dvc plots' curve
qlearn_greedy: ${.plots}/qlearn_greedy.csv
train_ann_curve: ${.plots}/train_ann_curve.csv
retrain_ann_curve: ${.plots}/retrain_ann_curve.csv
retrain_ann_evals: ${.plots}/retrain_ann_evals.csv
train_dqn_curve: ${.plots}/train_dqn_curve.csv
train_baseline_curve: ${.plots}/train_baseline_curve.csv   # each baseline's, in its own plots folder
ann_only_evals: ${.plots}/ann_only_evals.csv
learning_speed: ${.plots}/learning_speed.csv
