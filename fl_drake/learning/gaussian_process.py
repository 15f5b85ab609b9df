"""Exact Gaussian-process regression over a moving (sliding-window) dataset, numpy/scipy only.

The inverse ``Kinv = (K + (noise_variance + jitter) I)^{-1}`` of the kernel matrix and ``alpha = Kinv @ Y`` are kept in
capacity-sized ring buffers. A new sample replaces the oldest one in its slot by a Schur-complement downdate
(removal) followed by a block-inversion bordering update (insertion): ``O(n^2)`` per sample, no per-step
factorisation. A full Cholesky refactorisation every ``GPConfig.refactor_every`` updates bounds round-off drift.
"""

from __future__ import annotations

import copy
import math
from dataclasses import replace
from os import PathLike

import numpy as np

from fl_drake.learning._gp_io import _load_npz, _save_npz
from fl_drake.learning._gp_types import GPConfig, SquaredExponentialKernel, _is_int
from fl_drake.learning._kernel_math import (
    _as_matrix,
    _as_vector,
    _maximise_log_marginal_likelihood,
    _neg_log_marginal_likelihood,
    _positive_scale,
    _sq_dist,
)
from fl_drake.learning._sliding_inverse import _SlidingInverseMixin

__all__ = ["GPConfig", "OnlineGaussianProcess", "SquaredExponentialKernel"]


class OnlineGaussianProcess(_SlidingInverseMixin):
    """Multi-output exact GP (zero prior mean, shared kernel) over a sliding window of at most ``capacity`` samples.

    Parameters
    ----------
    input_dim : int
        Input dimension ``d``.
    output_dim : int
        Output dimension ``p``; all outputs share one kernel matrix and one factorisation.
    kernel : SquaredExponentialKernel
        Kernel with ``d`` lengthscales, in scaled input units (``x / input_scale``).
    config : GPConfig, optional
        Dataset policy and numerics; ``GPConfig()`` by default.
    input_scale : numpy.ndarray, optional
        ``(d,)`` positive; inputs are divided by it before the kernel. Ones by default.
    output_scale : numpy.ndarray, optional
        ``(p,)`` positive; targets are divided by it; predictions are returned in original units. Ones by default.
    """

    def __init__(
        self,
        input_dim: int,
        output_dim: int,
        kernel: SquaredExponentialKernel,
        config: GPConfig | None = None,
        input_scale: np.ndarray | None = None,
        output_scale: np.ndarray | None = None,
    ) -> None:
        for name, value in (("input_dim", input_dim), ("output_dim", output_dim)):
            if not _is_int(value) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, received {value!r}")
        if not isinstance(kernel, SquaredExponentialKernel):
            raise ValueError(f"kernel must be a SquaredExponentialKernel, received {type(kernel).__name__}")
        if kernel.input_dim != input_dim:
            raise ValueError(f"kernel.lengthscales must have length {input_dim}, received {kernel.input_dim}")
        config = GPConfig() if config is None else config
        if not isinstance(config, GPConfig):
            raise ValueError(f"config must be a GPConfig, received {type(config).__name__}")
        self._d, self._p = int(input_dim), int(output_dim)
        self._in_scale = _positive_scale(input_scale, self._d, "input_scale")
        self._out_scale = _positive_scale(output_scale, self._p, "output_scale")
        self._kernel, self._config = kernel, config
        self._allocate()

    # ------------------------------------------------------------------ dataset
    def add(self, x: np.ndarray, y: np.ndarray) -> bool:
        """Offer one sample; ``O(n^2)``. At capacity the oldest sample leaves (FIFO window).

        Parameters
        ----------
        x : numpy.ndarray
            ``(d,)`` input in original units; finite.
        y : numpy.ndarray
            ``(p,)`` target in original units; finite.

        Returns
        -------
        bool
            Whether the sample entered the dataset (decimation first, then the selection policy).
        """
        return self._add_finite(_as_vector(x, self._d, "x"), _as_vector(y, self._p, "y"))

    def _add_finite(self, x: np.ndarray, y: np.ndarray) -> bool:
        """:meth:`add` without input validation: ``x`` ``(d,)`` and ``y`` ``(p,)`` float arrays, already finite."""
        self._offered += 1
        cfg = self._config
        if cfg.decimation > 1 and (self._offered - 1) % cfg.decimation:
            return False
        z = x * self._zscale
        zz = float(np.dot(z, z))
        ys = y / self._out_scale
        n, cap = self._n, cfg.capacity
        k = self._kernel_row(z, zz, n)
        Bk = self._kinv_dot(k, n)
        if cfg.selection == "variance":
            var = self._sf2 - float(np.dot(k, Bk)) if n else self._sf2
            if math.sqrt(max(var, 0.0)) <= cfg.variance_threshold:
                return False
        if n < cap:
            self._insert_filling(n, k, Bk, x, y, z, zz, ys)
        else:
            self._insert_sliding(k, Bk, x, y, z, zz, ys)
        self._since_refactor += 1
        if self._since_refactor >= cfg.refactor_every:
            self._refactor()
        return True

    def add_batch(self, X: np.ndarray, Y: np.ndarray) -> int:
        """Offer samples row by row (oldest first), each through :meth:`add`.

        Parameters
        ----------
        X : numpy.ndarray
            ``(m, d)`` inputs, original units; finite.
        Y : numpy.ndarray
            ``(m, p)`` targets, original units; finite.

        Returns
        -------
        int
            Number of samples that entered the dataset.
        """
        X = _as_matrix(X, self._d, "X")
        Y = _as_matrix(Y, self._p, "Y", rows=X.shape[0])
        return sum(self.add(x, y) for x, y in zip(X, Y, strict=True))

    def reset(self) -> None:
        """Empty the dataset (and the decimation counter); hyperparameters are kept."""
        self._allocate()

    # ------------------------------------------------------------------ prediction
    def predict(self, X: np.ndarray, return_std: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Posterior mean (and latent-function std) at ``X``.

        Parameters
        ----------
        X : numpy.ndarray
            ``(d,)`` single query or ``(m, d)`` queries, original input units; finite.
        return_std : bool
            Also return the latent (noise-free) posterior std per output, in original output units.

        Returns
        -------
        numpy.ndarray or tuple[numpy.ndarray, numpy.ndarray]
            Mean ``(p,)`` or ``(m, p)`` in original output units; with ``return_std`` also the std, same shape.
        """
        X = np.asarray(X, dtype=float)
        n = self._n
        if X.ndim == 1:
            X = _as_vector(X, self._d, "X")
            if n == 0:
                mean = np.zeros(self._p)
                return (mean, math.sqrt(self._sf2) * self._out_scale) if return_std else mean
            z = X * self._zscale
            k = self._kernel_row(z, float(np.dot(z, z)), n)
            mean = np.dot(k, self._alpha[:n]) * self._out_scale
            if not return_std:
                return mean
            var = self._sf2 - float(np.dot(k, self._kinv_dot(k, n)))
            return mean, math.sqrt(max(var, 0.0)) * self._out_scale
        X = _as_matrix(X, self._d, "X")
        if n == 0:
            mean = np.zeros((X.shape[0], self._p))
            return (mean, np.full_like(mean, 1.0) * math.sqrt(self._sf2) * self._out_scale) if return_std else mean
        Kq = self._sf2 * np.exp(-0.5 * _sq_dist(X * self._zscale, self._Z[:n]))
        mean = (Kq @ self._alpha[:n]) * self._out_scale
        if not return_std:
            return mean
        var = self._sf2 - ((Kq @ self._Kinv[:n, :n]) * Kq).sum(1)
        return mean, np.sqrt(np.maximum(var, 0.0))[:, None] * self._out_scale

    def mean_gradient(self, x: np.ndarray) -> np.ndarray:
        """Analytic Jacobian of the posterior mean.

        Parameters
        ----------
        x : numpy.ndarray
            ``(d,)`` input, original units; finite.

        Returns
        -------
        numpy.ndarray
            ``(p, d)`` ``d mean / d x`` in original output units per original input unit.
        """
        x = _as_vector(x, self._d, "x")
        n = self._n
        if n == 0:
            return np.zeros((self._p, self._d))
        z = x * self._zscale
        k = self._kernel_row(z, float(np.dot(z, z)), n)
        dk_dz = k[:, None] * (self._Z[:n] - z)  # (n, d): d k_i / d z
        return self._out_scale[:, None] * (self._alpha[:n].T @ dk_dz) * self._zscale[None, :]

    # ------------------------------------------------------------------ hyperparameters
    def _theta(self) -> np.ndarray:
        k = self._kernel
        noise = max(self._config.noise_variance, 1e-300)
        return np.log(np.r_[np.asarray(k.lengthscales), k.signal_variance, noise])

    def log_marginal_likelihood(self) -> float:
        """Log marginal likelihood of the current dataset (summed over outputs, scaled output units); O(n^3)."""
        n = self._n
        if n == 0:
            return 0.0
        idx = self._order()
        Zs = self._X_raw[idx] / self._in_scale
        nll, _ = _neg_log_marginal_likelihood(self._theta(), Zs, self._Ys[idx], self._config.jitter)
        return -nll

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
    ) -> OnlineGaussianProcess:
        """Maximise the log marginal likelihood (L-BFGS-B over log-parameters, bounded), then refit the dataset.

        Lengthscales, signal variance and noise variance are optimised on the last ``capacity`` rows of
        ``(X, Y)``; the kernel and ``config.noise_variance`` are replaced, and the dataset becomes those rows
        (bypassing decimation/selection). Bounds are in scaled units (lengthscales: scaled input units; variances:
        scaled output units squared).

        Parameters
        ----------
        X : numpy.ndarray
            ``(m, d)`` inputs, original units.
        Y : numpy.ndarray
            ``(m, p)`` targets, original units.
        lengthscale_bounds, signal_variance_bounds, noise_variance_bounds : tuple[float, float]
            Positive ``(low, high)`` bounds.
        n_restarts : int
            Extra random starts (log-uniform within bounds) besides the current hyperparameters.
        seed : int or numpy.random.Generator or None
            Randomness for the restarts.
        maxiter : int
            Iteration limit per L-BFGS-B run.

        Returns
        -------
        OnlineGaussianProcess
            ``self``.
        """
        X = _as_matrix(X, self._d, "X")
        Y = _as_matrix(Y, self._p, "Y", rows=X.shape[0])
        if X.shape[0] < 2:
            raise ValueError(f"X must have at least 2 rows, received shape {X.shape}")
        cap = self._config.capacity
        bounds = (lengthscale_bounds, signal_variance_bounds, noise_variance_bounds)
        log_theta = _maximise_log_marginal_likelihood(
            self._theta(),
            X[-cap:] / self._in_scale,
            Y[-cap:] / self._out_scale,
            self._config.jitter,
            bounds,
            n_restarts,
            seed,
            maxiter,
        )
        theta = np.exp(log_theta)
        self._kernel = SquaredExponentialKernel(tuple(theta[: self._d]), float(theta[self._d]))
        self._config = replace(self._config, noise_variance=float(theta[self._d + 1]))
        self._set_dataset(X, Y)
        return self

    # ------------------------------------------------------------------ copies and files
    def copy(self) -> OnlineGaussianProcess:
        """Deep, independent copy (dataset, factorisation, counters)."""
        return copy.deepcopy(self)

    def save(self, path: str | PathLike) -> None:
        """Write kernel, config, scales, dataset buffers and counters to an ``.npz`` file (no pickle).

        Parameters
        ----------
        path : str or os.PathLike
            Destination file, written as given (no suffix is appended).
        """
        _save_npz(self, path)

    @classmethod
    def load(cls, path: str | PathLike) -> OnlineGaussianProcess:
        """Read a GP written by :meth:`save`; predictions and later updates match the saved object exactly.

        Parameters
        ----------
        path : str or os.PathLike
            File written by :meth:`save`.

        Returns
        -------
        OnlineGaussianProcess
            The restored GP.
        """
        return _load_npz(cls, path)

    # ------------------------------------------------------------------ properties
    @property
    def n_samples(self) -> int:
        """Number of samples currently in the dataset."""
        return self._n

    @property
    def X(self) -> np.ndarray:
        """``(n, d)`` dataset inputs in original units, insertion order (oldest first); a copy."""
        return self._X_raw[self._order()]

    @property
    def Y(self) -> np.ndarray:
        """``(n, p)`` dataset targets in original units, insertion order (oldest first); a copy."""
        return self._Y_raw[self._order()]

    @property
    def kernel(self) -> SquaredExponentialKernel:
        """Current kernel (scaled input units)."""
        return self._kernel

    @property
    def config(self) -> GPConfig:
        """Current configuration."""
        return self._config

    @property
    def input_dim(self) -> int:
        """Input dimension ``d``."""
        return self._d

    @property
    def output_dim(self) -> int:
        """Output dimension ``p``."""
        return self._p

    @property
    def input_scale(self) -> np.ndarray:
        """``(d,)`` input scale (a copy)."""
        return self._in_scale.copy()

    @property
    def output_scale(self) -> np.ndarray:
        """``(p,)`` output scale (a copy)."""
        return self._out_scale.copy()
