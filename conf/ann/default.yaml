# The Q-ANN (section III, V.A): 10 inputs scaled to [0, 1], n = round(sqrt(15) + a) sigmoid hidden
# units (eq. 1), 5 competitive outputs.
a: 4.0               # eq. (1): a in [1, 10]; 4 gives the paper's n = 8
trainer: paper       # paper: SDBP on W_ij (eq. 6) + Kohonen/LVQ on the output rows (eq. 7); modern: ablation
# eq. (6)'s rate. The paper's 0.01 belongs to MATLAB-style full-batch steepest descent over thousands
# of epochs; on our batch-mean MSE it learned nothing in 40 epochs (validation accuracy stuck at
# the majority class, 0.52), while 1.0 reached 0.62 (and 3.0 no better: 0.64 after 150 epochs).
lr_hidden: 1.0
lr_kohonen: 0.01     # eq. (7)'s rate, the paper's 0.01
score_scale: 5.0     # beta in y_m = exp(-beta d_m): with h in (0, 1)^n the distances are small; beta 1
                     # gave flat scores (0.52), 5 and 10 trained
epochs: 150
batch_size: 32
patience: 30         # early stopping on the held-out states' accuracy
val_share: 0.2       # only without validation samples (library use): a fifth of the states held out.
                     # The pipeline early-stops on the teacher's labels on the validation worlds
min_visits: 1        # drop samples whose state the table never updated (their label is a tie-break)
# The training set (docs/design.md section 2): observations (the continuous samples of the training
# worlds) or states ("input the state-action pairs in the Q table": one row per visited state, its
# mean observation, weighted by visits; stop rows added where the stop rule holds).
samples: observations
labels: kept             # observations: labels of the kept table, or `recorded` (the live table each was recorded under)
targets: greedy          # greedy: one-hot greedy action; q_values: the state's Q values scaled to [0, 1] as soft targets
class_weights: none      # balanced: every action weighs the same in the loss (forward is ~half the labels)
# The output rows W_m (ann.py's docstring; c = argmin_m ||h - W_m||^2 the winning row, y the label):
#   winner:     eq. (7) as printed, W_c <- W_c + lr_kohonen (h - W_c); the label never enters
#   target_row: W_y <- W_y + lr_kohonen (h - W_y), the target action's row (formerly `kohonen`,
#               a name now refused)
#   lvq1:       W_c <- W_c +/- lr_kohonen (h - W_c), + when c = y, - when not (LVQ1, beyond the
#               paper's text; the default, unchanged)
#   eq6:        no Kohonen step: the rows take eq. (6)'s MSE gradient step too, at lr_hidden
steps: batch             # what one step of eq. (6)-(7) averages over: batch (the mean over batch_size samples, each
                         # row moving by the weighted mean of its samples' eq. (7) steps) or sample (a step after
                         # every sample, at the paper's per-sample rates, e.g. 0.01 for both, a sample's weight as
                         # w / mean(w)); the paper trainer only. reports/studies/readings/ compares them.
output_rule: lvq1
input_scaling: minmax    # minmax: env bounds to [0, 1] (the 0.75 m sonar edge at 0.13); log_sonar: log range on
                         # the sonars (the edge at 0.46); standard: per-input z-score on the training set
dagger:                  # beyond the paper: the network drives, the table relabels what it reaches, training goes on
  rounds: 0              # 0: off
  epochs: 30             # further epochs per round
  max_steps: 500         # per rollout episode
