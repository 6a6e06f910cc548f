# Where each stage reads and writes, relative to the repository root. dvc.yaml takes its
# deps and outs from these keys (${paths.*}), so the paths live in one place.
train_worlds: data/worlds/train
unseen_worlds: data/worlds/unseen
qtable: data/qtable
models: data/models
reports: reports
metrics: reports/metrics
plots: reports/plots
eval: reports/eval
