"""Posterior-mean gradients of :class:`~fl_drake.learning.OnlineGaussianProcess` (private module, numpy only).

:class:`GPGradientMixin` holds the public gradient methods, vectorised over query points; the kernel evaluation and
the Jacobian itself are :func:`~fl_drake.learning._window_reads.mean_and_gradient` in scaled units, rescaled here to
original units.
"""

from __future__ import annotations

import numpy as np

from fl_drake.learning._kernel_math import as_points
from fl_drake.learning._sliding_inverse import SlidingWindowInverse
from fl_drake.learning._window_reads import cross_kernel, mean_and_gradient


class GPGradientMixin:
    """Gradient methods of :class:`~fl_drake.learning.OnlineGaussianProcess`.

    The class using this mixin sets the attributes annotated below (see ``OnlineGaussianProcess._set_hyper``).
    """

    _d: int
    _core: SlidingWindowInverse
    _zscale: np.ndarray
    _out_scale: np.ndarray
    _sf2: float

    def predict_with_gradient(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean and its analytic Jacobian, vectorised over query points (one kernel evaluation).

        Parameters
        ----------
        X : numpy.ndarray
            ``(d,)`` single query or ``(m, d)`` queries, original input units; finite.

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            Mean ``(p,)`` / ``(m, p)`` in original output units and ``d mean / d x`` ``(p, d)`` / ``(m, p, d)`` in
            original output units per original input unit.
        """
        Xq, single = as_points(X, self._d, "OnlineGaussianProcess.predict_with_gradient", "X")
        mean, grad = self._mean_and_gradient(Xq)
        return (mean[0], grad[0]) if single else (mean, grad)

    def mean_gradient(self, x: np.ndarray) -> np.ndarray:
        """Analytic Jacobian of the posterior mean, vectorised over query points.

        Parameters
        ----------
        x : numpy.ndarray
            ``(d,)`` input or ``(m, d)`` inputs, original units; finite.

        Returns
        -------
        numpy.ndarray
            ``(p, d)`` (or ``(m, p, d)``) ``d mean / d x`` in original output units per original input unit.
        """
        Xq, single = as_points(x, self._d, "OnlineGaussianProcess.mean_gradient", "x")
        grad = self._mean_and_gradient(Xq)[1]
        return grad[0] if single else grad

    def variance_ratio_with_gradient(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Latent posterior variance relative to the prior's, r = σ²(x)/σ²_prior ∈ [0, 1], and its gradient.

        r is 1 far from the data and near 0 where the data pin the function down (it is the same for every
        output: the kernel is shared). With the squared-exponential kernel k_i = sf2·exp(−|z − z_i|²/2) of the
        scaled inputs z, σ² = sf2 − kᵀK⁻¹k and ∂σ²/∂z = 2 Σ_i (K⁻¹k)_i k_i (z − z_i).

        Parameters
        ----------
        X : numpy.ndarray
            ``(m, d)`` queries (or one ``(d,)``), original input units; finite.

        Returns
        -------
        tuple[numpy.ndarray, numpy.ndarray]
            r ``(m,)`` (or a float) and ``dr / dx`` ``(m, d)`` (or ``(d,)``) per original input unit.
        """
        Xq, single = as_points(X, self._d, "OnlineGaussianProcess.variance_ratio_with_gradient", "X")
        core, m = self._core, Xq.shape[0]
        if core.n == 0:
            ratio, grad = np.ones(m), np.zeros((m, self._d))
        else:
            Zq = Xq * self._zscale
            Kq = cross_kernel(core, Zq)
            V = core.kinv_right(Kq) * Kq  # (m, n): (K⁻¹k)_i k_i
            ratio = np.clip(1.0 - V.sum(axis=1) / self._sf2, 0.0, 1.0)
            grad = 2.0 * (Zq * V.sum(axis=1)[:, None] - V @ core.Z[:core.n]) / self._sf2 * self._zscale
        return (float(ratio[0]), grad[0]) if single else (ratio, grad)

    def _mean_and_gradient(self, Xq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Mean ``(m, p)`` and Jacobian ``(m, p, d)`` at ``(m, d)`` validated queries, original units."""
        mean, grad = mean_and_gradient(self._core, Xq * self._zscale)
        return mean * self._out_scale, grad * (self._out_scale[:, None] * self._zscale)
