"""The time-offset scan of a run: the fit's cost at every offset of a fine grid, in
O(L log L) for a recording of L samples.

The cost of offset g, with the origin solved in closed form (its least-squares value, the
mean difference) or held, is::

    c(g) = sum_i |xy_i - COM(t_i - g) - o(g)|^2,   o(g) = mean_i (xy_i - COM(t_i - g)).

Evaluating the model afresh at every sample for every offset costs (samples x offsets), both
proportional to the recording's length. Here the model is evaluated once, on a shared time
grid of the offsets' own spacing delta = T / q (T the sample period): sample i at offset
g_m = lo + m delta sees the model at gait time t_i - g_m, which lies on that grid, between
grid points b_i - m and b_i - m + 1 with the same weight w_i for every m. So each term of
c(g_m) expanded (sum xy_i COM_i, sum COM_i^2, sum COM_i) is a cross-correlation of a sparse
series over the samples with a series over the grid, all offsets at once by FFT. For a
recording sampled at a fixed rate every w_i is 0 (the grid is placed on the samples' phase)
and the costs are those of the direct evaluation, to rounding; for jittered sample times the
model is interpolated linearly between grid points (an error of a^2 delta^2 / 8 in the
COM, a fraction of a millimetre, only in the ranking of the scan's candidates, which are then
refined on the data).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np


def correlate(x: np.ndarray, y: np.ndarray, count: int) -> np.ndarray:
    """R[m] = sum_k x[k] y[k + count - 1 - m] for m = 0..count-1 (x, y along axis 0; any
    trailing axes are summed over), by real FFT.

    ``y`` must have at least ``len(x) + count - 1`` entries.
    """
    n = len(x) + len(y) - 1
    size = 1 << max(1, (n - 1).bit_length())
    fx = np.fft.rfft(x[::-1], size, axis=0)
    fy = np.fft.rfft(y, size, axis=0)
    full = np.fft.irfft(fx * fy, size, axis=0)  # full[r + len(x) - 1] = sum_k x[k] y[k + r]
    lags = len(x) - 1 + (count - 1 - np.arange(count))
    out = full[lags]
    return out.reshape(count, -1).sum(axis=1)


def _spread(index: np.ndarray, weight: np.ndarray, values: np.ndarray | None,
            length: int) -> np.ndarray:
    """Sum of weight (times values) into bins ``index`` of a series of ``length``."""
    if values is None:
        return np.bincount(index, weight, length)
    return np.stack([np.bincount(index, weight * v, length) for v in values.T], axis=1)


def offset_costs(t: np.ndarray, xy: np.ndarray, lo: float, delta: float, count: int,
                 com_at: Callable[[np.ndarray], np.ndarray],
                 origin: np.ndarray | None) -> np.ndarray:
    """The cost c(g_m) of every offset g_m = lo + m delta, m = 0..count-1.

    Parameters
    ----------
    t : ndarray, shape (L,)
        Sample times, s (increasing).
    xy : ndarray, shape (L, a)
        Measured coordinates, m (a = 1 or 2 axes used).
    lo, delta : float
        First offset and the offsets' spacing, s.
    count : int
        Number of offsets.
    com_at : callable
        ``com_at(tau)``: the model's COM (m) at gait times tau (s), shape (len(tau), >= a).
    origin : ndarray or None
        The origin held (m, first a entries used), or None: solved at each offset.

    Returns
    -------
    ndarray, shape (count,)
        The cost at each offset, m^2.
    """
    axes = xy.shape[1]
    u = (np.asarray(t, float) - lo) / delta  # sample i sees gait time (u_i - m) delta
    phase = float(np.median(u - np.floor(u)))
    v = u - phase  # on the grid tau_j = (j + phase) delta: j = v_i - m
    b = np.floor(v).astype(np.int64)
    w = v - b  # 0 for a fixed sample rate (to rounding)
    b_min = int(b.min())
    j0 = b_min - (count - 1)  # the grid covers every b_i - m and b_i - m + 1
    length = int(b.max()) + 2 - b_min
    grid = int(b.max()) + 2 - j0
    G = np.asarray(com_at((np.arange(j0, j0 + grid) + phase) * delta), float)[:, :axes]
    k = (b - b_min).astype(np.int64)
    data = xy if origin is None else xy - np.asarray(origin, float)[:axes]
    A = _spread(k, 1 - w, data, length) + _spread(k + 1, w, data, length)
    W = _spread(k, 1 - w, None, length) + _spread(k + 1, w, None, length)
    B0 = _spread(k, (1 - w) ** 2, None, length) + _spread(k + 1, w ** 2, None, length)
    B1 = _spread(k, 2 * w * (1 - w), None, length)
    P = np.sum(G * G, axis=1)
    Q = np.r_[np.sum(G[:-1] * G[1:], axis=1), 0.0]
    cross = correlate(A, G, count)  # sum_i xy_i . COM_i
    square = correlate(B0, P, count) + correlate(B1, Q, count)  # sum_i |COM_i|^2
    cost = float(np.sum(data * data)) - 2 * cross + square
    if origin is None:  # less n |mean d|^2, d_i = xy_i - COM_i
        total = np.sum(data, axis=0)[None, :] - _correlate_axes(W, G, count)
        cost = cost - np.sum(total * total, axis=1) / len(t)
    return np.maximum(cost, 0.0)


def _correlate_axes(x: np.ndarray, G: np.ndarray, count: int) -> np.ndarray:
    """Per axis of G: sum_k x[k] G[k + count - 1 - m, axis], shape (count, axes)."""
    return np.stack([correlate(x, G[:, a], count) for a in range(G.shape[1])], axis=1)


def scan_grid(lo: float, hi: float, sample_period: float, max_step: float
              ) -> tuple[float, int]:
    """The offsets' spacing (s) and count for [lo, hi]: the sample period over the smallest
    integer q that makes it at most ``max_step``, so that every offset puts the samples on
    one shared grid of gait times."""
    q = max(1, math.ceil(sample_period / max_step - 1e-9))
    delta = sample_period / q
    return delta, int(math.floor((hi - lo) / delta + 1e-9)) + 1
