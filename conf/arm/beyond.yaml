# The beyond arm: the best Q-ANN-family variant on validation, anything allowed (LVQ1, exploration
# while retraining, shaped terminal terms): the base config as it is (conf/ann, conf/retrain,
# conf/reward: the studies of reports/studies/ chose it on the validation worlds).
{}
