"""Batch reads of a :class:`~fl_drake.learning._sliding_inverse.SlidingWindowInverse` (private module, numpy only).

Queries of many points at once (the planner's batched means and gradients, ``predict`` of an ``(m, d)`` array) read
only the window's public arrays -- the augmented scaled inputs ``ZC = [Z | log sf2 − |z_i|²/2 | 1]`` and ``alpha`` --
never its inverse.
"""

from __future__ import annotations

import numpy as np

from fl_drake.learning._sliding_inverse import SlidingWindowInverse


def cross_kernel(core: SlidingWindowInverse, Zq: np.ndarray) -> np.ndarray:
    """Kernel ``(m, n)`` between scaled queries ``Zq`` ``(m, d)`` and the window's samples.

    The exponent ``log sf2 − |z − z_i|² / 2`` is ``[z, 1, −|z|²/2] · [z_i, log sf2 − |z_i|²/2, 1]``: one matrix
    product with ``core.ZC`` (the formula of :meth:`SlidingWindowInverse.kernel_row`).
    """
    m, d = Zq.shape
    Q = np.empty((m, d + 2))
    Q[:, :d] = Zq
    Q[:, d] = 1.0
    Q[:, d + 1] = np.einsum("ij,ij->i", Zq, Zq)
    Q[:, d + 1] *= -0.5
    E = Q @ core.ZC[:core.n].T
    np.minimum(E, core.log_sf2, out=E)  # squared distance >= 0 despite round-off
    return np.exp(E, out=E)


def mean_and_gradient(core: SlidingWindowInverse, Zq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean ``(m, p)`` and ``d mean / d z`` ``(m, p, d)`` at scaled queries, scaled output units.

    ``d mean_o / d z = sum_i A_io k_i (z_i - z) = G_o - mean_o (z - c)`` with ``G_o = sum_i A_io k_i (z_i - c)``:
    mean and all ``G_o`` come from one matrix product; the centre ``c`` (mean of the samples) keeps the subtraction
    well conditioned far from the origin.
    """
    m, d = Zq.shape
    p = core.alpha.shape[1]
    n = core.n
    if n == 0:
        return np.zeros((m, p)), np.zeros((m, p, d))
    A = core.alpha[:n]
    Z = core.Z[:n]
    c = Z.mean(0)
    W = np.empty((n, p, d + 1))  # per output: A_o * (Z - c) and A_o
    np.multiply(A[:, :, None], (Z - c)[:, None, :], out=W[:, :, :d])
    W[:, :, d] = A
    GM = (cross_kernel(core, Zq) @ W.reshape(n, p * (d + 1))).reshape(m, p, d + 1)
    mean = GM[:, :, d]
    G = GM[:, :, :d]
    G -= mean[:, :, None] * (Zq - c)[:, None, :]
    return mean, G
