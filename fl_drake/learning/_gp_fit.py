"""Hyperparameters of :class:`~fl_drake.learning.OnlineGaussianProcess`: marginal likelihood and its maximisation
(private module, numpy/scipy).

:class:`GPHyperparameterMixin` holds the public methods; the likelihood, its gradient and the bounded L-BFGS-B runs
are :func:`~fl_drake.learning._kernel_math.neg_log_marginal_likelihood` and
:func:`~fl_drake.learning._kernel_math.maximise_log_marginal_likelihood` over log-parameters.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Self

import numpy as np

from fl_drake._blas import limit_for
from fl_drake._validation import integer
from fl_drake.learning._gp_types import GPConfig, SquaredExponentialKernel
from fl_drake.learning._kernel_math import (
    array_error,
    as_matrix,
    check_bounds,
    maximise_log_marginal_likelihood,
    neg_log_marginal_likelihood,
)
from fl_drake.learning._sliding_inverse import SlidingWindowInverse


class GPHyperparameterMixin:
    """Hyperparameter methods of :class:`~fl_drake.learning.OnlineGaussianProcess`.

    The class using this mixin sets the attributes annotated below and defines ``_set_hyper(kernel, config)``
    (new kernel and configuration, empty dataset).
    """

    _d: int
    _p: int
    _kernel: SquaredExponentialKernel
    _config: GPConfig
    _core: SlidingWindowInverse
    _in_scale: np.ndarray
    _out_scale: np.ndarray
    _zscale: np.ndarray

    def _theta(self) -> np.ndarray:
        k = self._kernel
        noise = max(self._config.noise_variance, 1e-300)
        return np.log(np.r_[np.asarray(k.lengthscales), k.signal_variance, noise])

    @limit_for
    def log_marginal_likelihood(self) -> float:
        """Log marginal likelihood of the current dataset (summed over outputs, scaled output units); O(n^3)."""
        core = self._core
        if core.n == 0:
            return 0.0
        idx = core.order()
        Zs = core.X[idx] / self._in_scale
        nll, _ = neg_log_marginal_likelihood(self._theta(), Zs, core.Ys[idx], self._config.jitter)
        return -nll

    @limit_for
    def fit_hyperparameters(
        self,
        X: np.ndarray,
        Y: np.ndarray,
        *,
        lengthscale_bounds: tuple[float, float] = (1e-2, 1e3),
        signal_variance_bounds: tuple[float, float] = (1e-4, 1e4),
        noise_variance_bounds: tuple[float, float] = (1e-8, 1e1),
        n_restarts: int = 0,
        seed: int | np.random.Generator | None = 0,
        maxiter: int = 200,
    ) -> Self:
        """Maximise the log marginal likelihood (L-BFGS-B over log-parameters, bounded), then refit the dataset.

        Lengthscales, signal variance and noise variance are optimised on the last ``capacity`` rows of
        ``(X, Y)``; the kernel and ``config.noise_variance`` are replaced, and the dataset becomes those rows
        (bypassing decimation/selection; the decimation counter restarts). Bounds are in scaled units
        (lengthscales: scaled input units; variances: scaled output units squared).

        Parameters
        ----------
        X : numpy.ndarray
            ``(m, d)`` inputs, original units; ``m >= 2``.
        Y : numpy.ndarray
            ``(m, p)`` targets, original units.
        lengthscale_bounds, signal_variance_bounds, noise_variance_bounds : tuple[float, float]
            Positive ``(low, high)`` bounds.
        n_restarts : int
            Extra random starts (log-uniform within bounds) besides the current hyperparameters (>= 0).
        seed : int or numpy.random.Generator or None
            Randomness for the restarts.
        maxiter : int
            Iteration limit per L-BFGS-B run (>= 1).

        Returns
        -------
        OnlineGaussianProcess
            ``self``.
        """
        owner = "OnlineGaussianProcess.fit_hyperparameters"
        X = as_matrix(X, self._d, owner, "X")
        Y = as_matrix(Y, self._p, owner, "Y", rows=X.shape[0])
        if X.shape[0] < 2:
            raise array_error(owner, "X", "at least 2 rows", f"an array of shape {X.shape}")
        bounds = tuple(check_bounds(owner, name, value) for name, value in (
            ("lengthscale_bounds", lengthscale_bounds),
            ("signal_variance_bounds", signal_variance_bounds),
            ("noise_variance_bounds", noise_variance_bounds),
        ))
        n_restarts = integer(owner, "n_restarts", n_restarts, 0)
        maxiter = integer(owner, "maxiter", maxiter, 1)
        if seed is not None and not isinstance(seed, np.random.Generator):
            seed = integer(owner, "seed", seed, 0)
        cap = self._config.capacity
        log_theta = maximise_log_marginal_likelihood(
            self._theta(), X[-cap:] / self._in_scale, Y[-cap:] / self._out_scale, self._config.jitter,
            bounds, n_restarts, seed, maxiter,
        )
        theta = np.exp(log_theta)
        kernel = SquaredExponentialKernel(tuple(theta[: self._d]), float(theta[self._d]))
        self._set_hyper(kernel, replace(self._config, noise_variance=float(theta[self._d + 1])))
        X, Y = X[-cap:], Y[-cap:]
        Z = X * self._zscale
        self._core.restore(X, Y, Z, np.einsum("ij,ij->i", Z, Z), Y / self._out_scale, None, None, None)
        return self
