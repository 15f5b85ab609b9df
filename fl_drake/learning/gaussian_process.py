"""Exact Gaussian-process regression over a moving (sliding-window) dataset, numpy/scipy only.

The inverse ``Kinv = (K + (noise_variance + jitter) I)^{-1}`` of the kernel matrix and ``alpha = Kinv @ Y`` are kept in
capacity-sized ring buffers. A new sample replaces the oldest one in its slot by a Schur-complement downdate
(removal) followed by a block-inversion bordering update (insertion), fused into one symmetric rank-2 update of the
lower triangle of ``Kinv``; these updates are collected and added four at a time by one BLAS-3 ``dsyr2k``
(see :mod:`fl_drake.learning._sliding_inverse`): ``O(n^2)`` per sample, no per-step factorisation. A full Cholesky
refactorisation every ``GPConfig.refactor_every`` updates bounds round-off drift.

:class:`OnlineGaussianProcess` defines the dataset, prediction, state and property methods here; it inherits the
mean gradients from :mod:`fl_drake.learning._gp_gradient`, the hyperparameter fit from
:mod:`fl_drake.learning._gp_fit` and the ``.npz`` files from :mod:`fl_drake.learning._gp_io` (private mixins).

BLAS threads: the ``O(n^3)`` and batch methods (``fit_hyperparameters``, ``log_marginal_likelihood``, ``refactor``,
``add_batch``) run with one BLAS thread whatever ``OPENBLAS_NUM_THREADS`` says (:mod:`fl_drake._blas`), the
per-sample ones (``add``, ``predict``, ``add_and_predict``, the gradients) do not: limiting and restoring the thread
count costs tens of microseconds, a large part of one update, so the loop that calls them limits BLAS once around the
whole run (``with fl_drake._blas.single_threaded_blas(): ...``), inside which the heavy methods' own limit is a
nested, half-microsecond no-op.
"""

from __future__ import annotations

import copy
import math

import numpy as np

from fl_drake._blas import limit_for
from fl_drake._validation import boolean, fail, instance, integer
from fl_drake.choices import Selection
from fl_drake.learning._gp_fit import GPHyperparameterMixin
from fl_drake.learning._gp_gradient import GPGradientMixin
from fl_drake.learning._gp_io import GPFileError, GPFileMixin
from fl_drake.learning._gp_state import build_state, parse_state
from fl_drake.learning._gp_types import GPConfig, SquaredExponentialKernel
from fl_drake.learning._kernel_math import as_matrix, as_points, as_vector, positive_scale
from fl_drake.learning._sliding_inverse import SlidingWindowInverse
from fl_drake.learning._window_reads import cross_kernel

__all__ = ["GPConfig", "GPFileError", "OnlineGaussianProcess", "SquaredExponentialKernel"]

_OWNER = "OnlineGaussianProcess"
_ddot = np.dot


class OnlineGaussianProcess(GPGradientMixin, GPHyperparameterMixin, GPFileMixin):
    """Multi-output exact GP (zero prior mean, shared kernel) over a sliding window of at most ``capacity`` samples.

    Parameters
    ----------
    input_dim : int
        Input dimension ``d`` (>= 1).
    output_dim : int
        Output dimension ``p`` (>= 1); all outputs share one kernel matrix and one factorisation.
    kernel : SquaredExponentialKernel
        Kernel with ``d`` lengthscales, in scaled input units (``x / input_scale``).
    config : GPConfig, optional
        Dataset policy and numerics; ``GPConfig()`` by default.
    input_scale : numpy.ndarray, optional
        ``(d,)`` positive; inputs are divided by it before the kernel. Ones by default.
    output_scale : numpy.ndarray, optional
        ``(p,)`` positive; targets are divided by it; predictions are returned in original units. Ones by default.

    Notes
    -----
    Every wrong argument raises ``ValueError("OnlineGaussianProcess[.method].name: expected ..., received ...")``.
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
        self._d = integer(_OWNER, "input_dim", input_dim, 1)
        self._p = integer(_OWNER, "output_dim", output_dim, 1)
        instance(_OWNER, "kernel", kernel, SquaredExponentialKernel)
        if kernel.input_dim != self._d:
            raise fail(_OWNER, "kernel", f"a SquaredExponentialKernel with {self._d} lengthscales (input_dim)", kernel)
        config = GPConfig() if config is None else instance(_OWNER, "config", config, GPConfig)
        self._in_scale = positive_scale(input_scale, self._d, _OWNER, "input_scale")
        self._out_scale = positive_scale(output_scale, self._p, _OWNER, "output_scale")
        self._set_hyper(kernel, config)

    def __repr__(self) -> str:
        return (f"OnlineGaussianProcess(input_dim={self._d}, output_dim={self._p}, n_samples={self._core.n}, "
                f"capacity={self._config.capacity})")

    def _set_hyper(self, kernel: SquaredExponentialKernel, config: GPConfig) -> None:
        """Set kernel and config, derived constants, and an empty dataset."""
        self._kernel, self._config = kernel, config
        self._zscale = 1.0 / (self._in_scale * np.asarray(kernel.lengthscales))
        self._inv_out_scale = 1.0 / self._out_scale
        self._sf2 = kernel.signal_variance
        self._log_sf2 = math.log(self._sf2)
        self._decimation = config.decimation
        self._by_variance = config.selection == Selection.VARIANCE
        self._threshold = config.variance_threshold
        self._offered = 0  # decimation counter
        self._core = SlidingWindowInverse(config.capacity, self._d, self._p, self._sf2, config.noise_variance,
                                          config.jitter, config.refactor_every)

    # ------------------------------------------------------------------ dataset
    def add(self, x: np.ndarray, y: np.ndarray, *, validate: bool = True) -> bool:
        """Offer one sample; ``O(n^2)``. At capacity the oldest sample leaves (FIFO window).

        Parameters
        ----------
        x : numpy.ndarray
            ``(d,)`` input in original units; finite.
        y : numpy.ndarray
            ``(p,)`` target in original units; finite.
        validate : bool
            Check shapes and finiteness (``ValueError`` if wrong). ``False`` skips the checks for hot paths: then
            ``x`` and ``y`` must already be finite float arrays of shapes ``(d,)`` and ``(p,)``.

        Returns
        -------
        bool
            Whether the sample entered the dataset (decimation first, then the selection policy).
        """
        if validate:
            x = as_vector(x, self._d, "OnlineGaussianProcess.add", "x")
            y = as_vector(y, self._p, "OnlineGaussianProcess.add", "y")
        self._offered += 1
        if self._decimation > 1 and (self._offered - 1) % self._decimation:
            return False
        core = self._core
        z = core.zq  # work buffers of the core: no allocation on the hot path
        np.multiply(x, self._zscale, out=z)
        zz = float(_ddot(z, z))
        k = core.kernel_row(z, zz)
        v = None
        if self._by_variance:
            v = core.kinv_dot(k)
            var = self._sf2 - float(_ddot(k, v)) if core.n else self._sf2
            if math.sqrt(max(var, 0.0)) <= self._threshold:
                return False
        ys = core.ys
        np.multiply(y, self._inv_out_scale, out=ys)
        core.insert(x, y, z, zz, ys, k, v)
        return True

    def add_and_predict(self, x: np.ndarray, y: np.ndarray, query: np.ndarray, *, validate: bool = True
                        ) -> np.ndarray:
        """Offer one sample, then the posterior mean at ``query``: ``add(x, y)`` then ``predict(query)``, faster.

        With a full FIFO window (the sliding steady state) one matrix product gives the kernel rows of both
        points against the window, and the query's row is then corrected in the one slot the sample took.

        Parameters
        ----------
        x : numpy.ndarray
            ``(d,)`` input of the sample, original units; finite.
        y : numpy.ndarray
            ``(p,)`` its target, original units; finite.
        query : numpy.ndarray
            ``(d,)`` where to predict, original units; finite.
        validate : bool
            Check shapes and finiteness (``ValueError`` if wrong); ``False`` for hot paths (finite float arrays of
            the right shapes).

        Returns
        -------
        numpy.ndarray
            ``(p,)`` posterior mean at ``query`` (original output units) after the sample was offered.
        """
        if validate:
            owner = "OnlineGaussianProcess.add_and_predict"
            x = as_vector(x, self._d, owner, "x")
            y = as_vector(y, self._p, owner, "y")
            query = as_vector(query, self._d, owner, "query")
        core = self._core
        if core.n < core.capacity or self._by_variance or self._decimation > 1:
            self.add(x, y, validate=False)
            return self.predict(query, validate=False)
        self._offered += 1
        np.multiply(x, self._zscale, out=core.pair_zx)
        np.multiply(query, self._zscale, out=core.pair_zq)
        zz = core.pair_kernel_rows()
        ys = core.ys
        np.multiply(y, self._inv_out_scale, out=ys)
        core.insert(x, y, core.pair_zx, zz, ys, core.new_sample_row)
        mean = core.query_mean()
        mean *= self._out_scale
        return mean

    @limit_for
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
        X = as_matrix(X, self._d, "OnlineGaussianProcess.add_batch", "X")
        Y = as_matrix(Y, self._p, "OnlineGaussianProcess.add_batch", "Y", rows=X.shape[0])
        return sum(self.add(x, y, validate=False) for x, y in zip(X, Y, strict=True))

    def reset(self) -> None:
        """Empty the dataset (and the decimation counter); hyperparameters are kept."""
        self._set_hyper(self._kernel, self._config)

    @limit_for
    def refactor(self) -> None:
        """Recompute ``Kinv`` and ``alpha`` from scratch (Cholesky, ``O(n^3)``); what ``refactor_every`` schedules."""
        self._core.refactor()

    # ------------------------------------------------------------------ prediction
    def predict(self, X: np.ndarray, return_std: bool = False, *, validate: bool = True
                ) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        """Posterior mean (and latent-function std) at ``X``.

        Parameters
        ----------
        X : numpy.ndarray
            ``(d,)`` single query or ``(m, d)`` queries, original input units; finite.
        return_std : bool
            Also return the latent (noise-free) posterior std per output, in original output units.
        validate : bool
            Check the shape and finiteness (``ValueError`` if wrong). ``False`` skips the checks for hot paths:
            then ``X`` must already be a finite float array of shape ``(d,)`` (the mean is returned as a new array).

        Returns
        -------
        numpy.ndarray or tuple[numpy.ndarray, numpy.ndarray]
            Mean ``(p,)`` or ``(m, p)`` in original output units; with ``return_std`` also the std, same shape.
        """
        core = self._core
        if not validate and return_std is False and core.n:  # the hot path: one query, mean only
            z = core.zq
            np.multiply(X, self._zscale, out=z)
            k = core.kernel_row(z, float(_ddot(z, z)))
            mean = _ddot(k, core.alpha if core.n == core.capacity else core.alpha[:core.n])
            mean *= self._out_scale
            return mean
        Xq, single = as_points(X, self._d, "OnlineGaussianProcess.predict", "X")
        if return_std is not False:
            boolean("OnlineGaussianProcess.predict", "return_std", return_std)
        n = core.n
        if n == 0:
            mean = np.zeros((Xq.shape[0], self._p))
            std = np.broadcast_to(math.sqrt(self._sf2) * self._out_scale, mean.shape).copy()
            return ((mean[0], std[0]) if single else (mean, std)) if return_std else (mean[0] if single else mean)
        if single:
            z = Xq[0] * self._zscale
            k = core.kernel_row(z, float(_ddot(z, z)))
            mean = _ddot(k, core.alpha[:n]) * self._out_scale
            if not return_std:
                return mean
            var = self._sf2 - float(_ddot(k, core.kinv_dot(k)))
            return mean, math.sqrt(max(var, 0.0)) * self._out_scale
        Kq = cross_kernel(core, Xq * self._zscale)
        mean = (Kq @ core.alpha[:n]) * self._out_scale
        if not return_std:
            return mean
        var = self._sf2 - np.einsum("ij,ij->i", core.kinv_right(Kq), Kq)
        return mean, np.sqrt(np.maximum(var, 0.0))[:, None] * self._out_scale

    # ------------------------------------------------------------------ state, copies and files
    def to_state(self) -> dict:
        """Complete state as plain data: ``{"meta": JSON-ready dict, "arrays": dict of numpy arrays (copies)}``.

        ``meta``: ``input_dim``, ``output_dim``, ``kernel`` (``lengthscales``, ``signal_variance``), ``config``
        (:meth:`GPConfig.to_dict`), ``n_samples``, ``head`` (slot of the oldest sample once full), ``offered``
        (decimation counter), ``since_refactor``. ``arrays`` (slot order, ``n = n_samples``): ``X`` ``(n, d)``,
        ``Y`` ``(n, p)`` (original units), ``sq_norms`` ``(n,)`` (squared norms of the scaled inputs),
        ``kinv_base`` ``(n, n)`` symmetric and ``kinv_pairs`` ``(n, 2 r)`` (columns ``a_1, c_1, ..., a_r, c_r``,
        ``r < 8``, only when the window is full) with ``Kinv = kinv_base + sum_j (c_j c_j' - a_j a_j')`` the inverse
        regularised kernel matrix (rank-2 updates not yet added to the base), ``alpha = Kinv @ (Y / output_scale)``
        ``(n, p)``, ``input_scale`` ``(d,)``, ``output_scale`` ``(p,)``. :meth:`from_state` inverts it
        bit-identically.

        Returns
        -------
        dict
            The state.
        """
        return build_state(self._d, self._p, self._kernel, self._config, self._in_scale, self._out_scale,
                           self._offered, self._core)

    @classmethod
    def from_state(cls, state: dict) -> OnlineGaussianProcess:
        """Rebuild a GP from :meth:`to_state` output (validated: ``ValueError`` naming the wrong entry).

        A state with a basis (``meta["basis"]``, written by :class:`~fl_drake.learning.basis_gp.BasisGaussianProcess`)
        comes back as that subclass, so :meth:`load` restores either kind.

        Parameters
        ----------
        state : dict
            ``{"meta": ..., "arrays": ...}`` as returned by :meth:`to_state` (arrays may be any array-likes).

        Returns
        -------
        OnlineGaussianProcess
            A GP whose predictions and future updates are bit-identical to those of the exported one.
        """
        if cls is OnlineGaussianProcess and isinstance(state, dict) and "basis" in (state.get("meta") or ()):
            from fl_drake.learning.basis_gp import BasisGaussianProcess  # a subclass: imported here, not above

            return BasisGaussianProcess.from_state(state)
        s = parse_state(state, "OnlineGaussianProcess.from_state")
        gp = cls(s.input_dim, s.output_dim, s.kernel, s.config, s.input_scale, s.output_scale)
        gp._offered = s.offered
        gp._core.restore(s.X, s.Y, s.Z, s.sq_norms, s.Y / gp._out_scale, s.kinv_base, s.kinv_pairs, s.alpha, s.head,
                         s.since_refactor)
        return gp

    def copy(self) -> OnlineGaussianProcess:
        """Deep, independent copy (dataset, factorisation, counters)."""
        return copy.deepcopy(self)

    # ------------------------------------------------------------------ properties
    @property
    def n_samples(self) -> int:
        """Number of samples currently in the dataset."""
        return self._core.n

    @property
    def X(self) -> np.ndarray:
        """``(n, d)`` dataset inputs in original units, insertion order (oldest first); a copy."""
        return self._core.X[self._core.order()]

    @property
    def Y(self) -> np.ndarray:
        """``(n, p)`` dataset targets in original units, insertion order (oldest first); a copy."""
        return self._core.Y[self._core.order()]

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
