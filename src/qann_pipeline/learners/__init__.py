"""The learners: the quantized state, tabular Q-learning and its table, the export to training
samples, the Q-ANN (supervised, then retrained from the reward), the ANN-only comparator, the
DQN baseline, the controllers every one of them runs as (and the references'), and their
compiled loops and kernels."""
