"""The supervised Q-ANN's per-sample steps (``ann.steps: sample``) in compiled code (numba).

One epoch of the ``paper`` trainer with a step after every sample, in the epoch's shuffled order:
the same arithmetic as :func:`qann_pipeline.learners.ann.paper_step` on a batch of one with
``w_norm = mean(w)`` (a test checks it for every output rule), written out in loops because
tens of thousands of numpy calls an epoch would take minutes. Per sample k, with r_k = w_k / w_norm
(1 without weights) and beta the score scale:

    h = sigmoid(W s_k + b),  d_m = ||h - P_m||^2,  y_m = exp(-beta d_m),  c = argmin_m d_m
    E_k = r_k sum_m (y_m - t_km)^2 / 2                                         (the loss, eq. 6)
    W <- W - lr_hidden dE_k/dW,  b <- b - lr_hidden dE_k/db                      eq. (6)

then the output rows (``RULE_CODES``): ``winner`` P_c += lr_kohonen r_k (h - P_c); ``target_row``
P_y += lr_kohonen r_k (h - P_y); ``lvq1`` P_c += s lr_kohonen r_k (h - P_c), s = +1 if c = y_k
else -1 (eq. 7); ``eq6`` P <- P - lr_hidden dE_k/dP. Every row step uses h and P from before
the sample's step. The weights stay float32 arrays (as the numpy trainer's); each sample's
arithmetic runs in float64.
"""

from __future__ import annotations

import math

import numpy as np

from ..envs.physics import jit

RULE_CODES = {"winner": 0, "target_row": 1, "lvq1": 2, "eq6": 3}  # ANNConfig.output_rule
WINNER, TARGET_ROW, LVQ1, EQ6 = 0, 1, 2, 3


@jit
def paper_epoch(W, b, P, s, y, w, t, order, rule, lr_hidden, lr_kohonen, beta, w_norm):  # noqa: C901  (a numba kernel: one compiled loop)
    """One epoch of per-sample steps, in place on ``W`` (n_h, n_i), ``b`` (n_h,), ``P`` (n_o, n_h):
    the samples ``order[0], order[1], ...`` of the scaled inputs ``s`` (n, n_i), labels ``y``,
    weights ``w`` and targets ``t`` (n, n_o), output rule ``rule`` (:data:`RULE_CODES`). Returns
    the sum over the epoch of the per-sample losses E_k (each before its step)."""
    n_h, n_i = W.shape
    n_o = P.shape[0]
    h = np.empty(n_h)
    diff = np.empty((n_o, n_h))
    g = np.empty(n_o)
    dz = np.empty(n_h)
    total = 0.0
    for q in range(order.shape[0]):
        k = order[q]
        for j in range(n_h):
            a = 0.0
            for i in range(n_i):
                a += W[j, i] * s[k, i]
            h[j] = 1.0 / (1.0 + math.exp(-(a + b[j])))
        r = w[k] / w_norm
        best, c = math.inf, 0
        loss = 0.0
        for m in range(n_o):
            d = 0.0
            for j in range(n_h):
                e = h[j] - P[m, j]
                diff[m, j] = e
                d += e * e
            if d < best:
                best, c = d, m
            score = math.exp(-beta * d)
            err = score - t[k, m]
            loss += 0.5 * err * err
            g[m] = r * err * (-beta * score)  # dE_k / dd_m
        total += r * loss
        for j in range(n_h):
            acc = 0.0
            for m in range(n_o):
                acc += g[m] * diff[m, j]
            dz[j] = 2.0 * acc * h[j] * (1.0 - h[j])  # dE_k / d(pre-activation j)
        for j in range(n_h):
            for i in range(n_i):
                W[j, i] -= lr_hidden * (dz[j] * s[k, i])
            b[j] -= lr_hidden * dz[j]
        if rule == EQ6:  # dE_k / dP_mj = -2 g_m (h_j - P_mj)
            for m in range(n_o):
                for j in range(n_h):
                    P[m, j] += lr_hidden * (2.0 * g[m] * diff[m, j])
            continue
        row, sign = c, 1.0
        if rule == TARGET_ROW:
            row = y[k]
        elif rule == LVQ1 and c != y[k]:
            sign = -1.0
        step = lr_kohonen * r * sign
        for j in range(n_h):
            P[row, j] += step * diff[row, j]  # diff[row] = h - P_row before the step
    return total
