# Where each stage reads and writes, relative to the repository root (or a sweep job's folder).
# This is the only place that names a file: dvc.yaml takes its deps and outs from these keys
# (${paths.*}) and the code reads them through qann_pipeline.paths.Paths.
# Folders
train_worlds: data/worlds/train
unseen_worlds: data/worlds/unseen
qtable_dir: data/qtable
models: data/models
reports: reports
metrics: reports/metrics          # one JSON per stage (committed)
headline: reports/headline        # one JSON per method: what `dvc metrics show` shows
timings: reports/timings          # wall times per stage: the only outputs that differ between reruns
plots: reports/plots
eval: reports/eval
figures: ${.reports}/figures
# Files
qtable: ${.qtable_dir}/qtable.npz
tables: ${.qtable_dir}/tables.parquet
samples: ${.qtable_dir}/samples.parquet
qann: ${.models}/qann.pt
qann_retrained: ${.models}/qann_retrained.pt
dqn: ${.models}/dqn.zip
episodes: ${.eval}/episodes.csv
trajectories: ${.eval}/trajectories.csv
robustness: ${.eval}/robustness.csv
report: ${.reports}/report.md
qlearn_curve: ${.plots}/qlearn_curve.csv
qlearn_greedy: ${.plots}/qlearn_greedy.csv
train_ann_curve: ${.plots}/train_ann_curve.csv
retrain_ann_curve: ${.plots}/retrain_ann_curve.csv
retrain_ann_evals: ${.plots}/retrain_ann_evals.csv
train_dqn_curve: ${.plots}/train_dqn_curve.csv
