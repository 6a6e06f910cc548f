"""The Q-ANN's forward pass and its reward-driven updates in compiled code: one definition of the
arithmetic for every path that runs the network on a robot (one at a time, on a batch, in the
compiled retraining loop), so that they agree to the bit.

Inputs (``observation.transform``): log of the inputs where ``log_mask`` is 1 (of max(x, 1e-3)),
then (x - low) / span, clipped to [0, 1] when ``clip``. Hidden layer: sigmoid(W x + b), each
sum accumulated in input order. Output: the competitive layer's winner among the 4 motion rows,
the row nearest to h (squared distance summed in hidden order; ties to the lowest index).
"""

from __future__ import annotations

import math

import numpy as np

from ..envs.observation import LOG_FLOOR
from ..envs.physics import jit

N_MOTION = 4


@jit
def ann_inputs(obs, low, span, log_mask, clip, x):
    for i in range(obs.shape[0]):
        v = obs[i]
        if log_mask[i] > 0:
            v = math.log(v if v > LOG_FLOOR else LOG_FLOOR)
        z = (v - low[i]) / span[i]
        if clip:
            z = 0.0 if z < 0.0 else (1.0 if z > 1.0 else z)
        x[i] = z


@jit
def ann_hidden(obs, low, span, log_mask, clip, w, b, x, h):
    """Fills x (the network's inputs) and h (its hidden activations) for one observation."""
    ann_inputs(obs, low, span, log_mask, clip, x)
    for j in range(w.shape[0]):
        a = 0.0
        for i in range(w.shape[1]):
            a += w[j, i] * x[i]
        h[j] = 1.0 / (1.0 + math.exp(-(a + b[j])))


@jit
def ann_winner(h, rows):
    best, arg = math.inf, 0
    for m in range(N_MOTION):
        d = 0.0
        for j in range(h.shape[0]):
            e = rows[m, j] - h[j]
            d += e * e
        if d < best:
            best, arg = d, m
    return arg


@jit
def ann_winners(obs, low, span, log_mask, clip, w, b, rows, out):
    """The winner of each row of ``obs`` (n, 10): :func:`ann_hidden` and :func:`ann_winner`
    written out in one loop (the same operations in the same order, a third faster)."""
    n_h, n_i = w.shape
    x = np.empty(n_i)
    h = np.empty(n_h)
    for k in range(obs.shape[0]):
        for i in range(n_i):
            v = obs[k, i]
            if log_mask[i] > 0:
                v = math.log(v if v > LOG_FLOOR else LOG_FLOOR)
            z = (v - low[i]) / span[i]
            if clip:
                z = 0.0 if z < 0.0 else (1.0 if z > 1.0 else z)
            x[i] = z
        for j in range(n_h):
            a = 0.0
            for i in range(n_i):
                a += w[j, i] * x[i]
            h[j] = 1.0 / (1.0 + math.exp(-(a + b[j])))
        best, arg = math.inf, 0
        for m in range(N_MOTION):
            d = 0.0
            for j in range(n_h):
                e = rows[m, j] - h[j]
                d += e * e
            if d < best:
                best, arg = d, m
        out[k] = arg


@jit
def kohonen_signed(rows, action, h, sign, lr):
    """Eq. (7) signed by z_t: W_c <- W_c + sign lr (h - W_c)."""
    for j in range(h.shape[0]):
        rows[action, j] += sign * lr * (h[j] - rows[action, j])


@jit
def hidden_gradient_step(w, b, rows, x, h, action, z, beta, lr_hidden):
    """``hidden: reward_gradient``: W_ij <- W_ij - lr_hidden z dE_c/dW_ij (retrain.py's docstring)."""
    n_out, n_h = rows.shape[0], h.shape[0]
    y = np.empty(n_out)
    for m in range(n_out):
        d = 0.0
        for j in range(n_h):
            e = h[j] - rows[m, j]
            d += e * e
        y[m] = math.exp(-beta * d)
    for j in range(n_h):
        g = 0.0
        for m in range(n_out):
            t = 1.0 if m == action else 0.0
            g += ((y[m] - t) * y[m]) * (-2.0 * beta * (h[j] - rows[m, j]))
        dz = g * h[j] * (1.0 - h[j])
        for i in range(x.shape[0]):
            w[j, i] -= lr_hidden * z * (dz * x[i])
        b[j] -= lr_hidden * z * dz
