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
