"""Private sliding-window inverse ring buffer behind :class:`~fl_drake.learning.OnlineGaussianProcess`.

``Kinv = (K + (noise_variance + jitter) I)^{-1}`` (Fortran order, so BLAS updates it in place) and
``alpha = Kinv @ Ys`` live in capacity-sized slot buffers. Filling: bordering (block-inversion) update.
Sliding: the oldest slot is removed by a Schur-complement downdate and refilled by a bordering update, fused into
one in-place rank-2 ``dgemm``; ``alpha`` follows with O(n p) updates. Everything is O(n^2) per sample.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import blas

from fl_drake.learning._kernel_math import _spd_inverse, _sq_dist


class _SlidingInverseMixin:
    """Ring-buffer state and O(n^2) updates; the host class sets ``_d``, ``_p``, ``_config``, ``_kernel``,
    ``_in_scale`` and ``_out_scale`` before calling ``_allocate``."""

    def _allocate(self) -> None:
        cap, d, p = self._config.capacity, self._d, self._p
        self._X_raw = np.zeros((cap, d))  # original units, slot order
        self._Y_raw = np.zeros((cap, p))
        self._Z = np.zeros((cap, d))  # x / (input_scale * lengthscales)
        self._zz = np.zeros(cap)  # squared norms of the rows of _Z
        self._hzz = np.zeros(cap)  # 0.5 * _zz (derived; rebuilt by _sync_derived after a bulk write of _zz)
        self._Ys = np.zeros((cap, p))  # y / output_scale
        self._Kinv = np.zeros((cap, cap), order="F")
        self._alpha = np.zeros((cap, p))
        self._k = np.zeros(cap)
        self._U = np.zeros((cap, 2), order="F")
        self._W = np.zeros((cap, 2), order="F")
        self._coef = np.zeros(2)
        self._R = np.zeros((2, p))  # coefficients of the rank-2 alpha update
        self._dalpha = np.zeros((cap, p))
        self._n = 0
        self._head = 0  # slot of the oldest sample once the buffer is full (0 while filling)
        self._offered = 0  # decimation counter
        self._since_refactor = 0
        self._set_hyper_cache()

    def _set_hyper_cache(self) -> None:
        self._zscale = 1.0 / (self._in_scale * np.asarray(self._kernel.lengthscales))
        self._sf2 = self._kernel.signal_variance
        self._diag = self._sf2 + self._config.noise_variance + self._config.jitter
        self._tiny = 0.5 * (self._config.noise_variance + self._config.jitter)
        self._log_sf2 = math.log(self._sf2)

    def _sync_derived(self) -> None:
        """Rebuild the derived buffers (``_hzz``) after ``_zz`` was written in bulk (e.g. by a file load)."""
        np.multiply(self._zz, 0.5, out=self._hzz)

    def _order(self) -> np.ndarray:
        return (self._head + np.arange(self._n)) % self._config.capacity

    def _kernel_row(self, z: np.ndarray, zz: float, n: int) -> np.ndarray:
        """Write ``k(z, Z[:n])`` into the work buffer and return that ``(n,)`` view."""
        k = self._k[:n]
        np.dot(self._Z[:n], z, out=k)
        k -= self._hzz[:n]
        k += self._log_sf2 - 0.5 * zz  # k = log sf2 - |z - z_i|^2 / 2
        np.minimum(k, self._log_sf2, out=k)  # squared distance >= 0 despite round-off
        np.exp(k, out=k)
        return k

    def _kinv_dot(self, k: np.ndarray, n: int) -> np.ndarray:
        """``Kinv[:n, :n] @ k`` (symmetric BLAS on the full buffer, transposed C-order view while filling)."""
        if n == self._config.capacity:
            return blas.dsymv(1.0, self._Kinv, k)
        return np.dot(self._Kinv[:n, :n].T, k)

    def _store(self, i: int, x: np.ndarray, y: np.ndarray, z: np.ndarray, zz: float, ys: np.ndarray) -> None:
        self._X_raw[i], self._Y_raw[i], self._Z[i], self._Ys[i] = x, y, z, ys
        self._zz[i] = zz
        self._hzz[i] = 0.5 * zz

    def _refactor(self) -> None:
        """Recompute ``Kinv`` and ``alpha`` from scratch (Cholesky) over the active slots."""
        n = self._n
        self._Kinv[:] = 0.0
        self._alpha[:] = 0.0
        self._since_refactor = 0
        if n == 0:
            return
        Z = self._Z[:n]
        A = self._sf2 * np.exp(-0.5 * _sq_dist(Z, Z))
        A[np.diag_indices(n)] += self._config.noise_variance + self._config.jitter
        Kinv = _spd_inverse(A, self._config.jitter)
        self._Kinv[:n, :n] = Kinv
        self._alpha[:n] = Kinv @ self._Ys[:n]

    def _insert_filling(self, n, k, v, x, y, z, zz, ys) -> None:
        self._store(n, x, y, z, zz, ys)
        self._n = n + 1
        if n == 0:
            self._Kinv[0, 0] = 1.0 / self._diag
            self._alpha[0] = ys / self._diag
            return
        s = self._diag - float(np.dot(k, v))
        if not s > self._tiny:
            self._refactor()
            return
        r = (ys - np.dot(k, self._alpha[:n])) / s
        self._Kinv[:n, :n] += np.outer(v, v / s)
        self._Kinv[n, :n] = self._Kinv[:n, n] = -v / s
        self._Kinv[n, n] = 1.0 / s
        self._alpha[:n] -= np.outer(v, r)
        self._alpha[n] = r

    def _insert_sliding(self, k, Bk, x, y, z, zz, ys) -> None:
        i = self._head
        self._head = (i + 1) % self._config.capacity
        U, W, Kinv, alpha = self._U, self._W, self._Kinv, self._alpha
        b = U[:, 0]
        b[:] = Kinv[:, i]
        bii = b[i]
        ki = k[i]
        k[i] = 0.0  # the new point does not see the evicted one
        kb = float(np.dot(b, k))
        v = U[:, 1]
        np.multiply(b, -(ki + kb / bii), out=v)
        v += Bk  # (Kinv without slot i) @ k
        v[i] = 0.0
        s = self._diag - float(np.dot(k, v))
        if not s > self._tiny:
            self._store(i, x, y, z, zz, ys)
            self._refactor()
            return
        R = self._R
        np.multiply(alpha[i], 1.0 / bii, out=R[0])  # downdate: alpha without sample i = alpha - b R[0]
        r = R[1]
        np.dot(k, alpha, out=r)  # k[i] = 0, so k @ (alpha - b R[0]) = k @ alpha - kb R[0]
        r -= ys
        r -= kb * R[0]
        r *= -1.0 / s  # r = (ys - k @ alpha_downdated) / s
        np.dot(U, R, out=self._dalpha)
        alpha -= self._dalpha  # alpha - b R[0] - v r
        alpha[i] = r
        coef = self._coef
        coef[0], coef[1] = 1.0 / bii, -1.0 / s
        np.multiply(U, coef, out=W)  # W = [b / bii, -v / s]
        out = blas.dgemm(-1.0, U, W, 1.0, Kinv, trans_b=1, overwrite_c=1)  # Kinv -= b b'/bii - v v'/s, in place
        if out is not Kinv:  # pragma: no cover - only if the buffer lost Fortran order
            Kinv[:] = out
        Kinv[:, i] = W[:, 1]
        Kinv[i, :] = W[:, 1]
        Kinv[i, i] = 1.0 / s
        self._store(i, x, y, z, zz, ys)

    def _set_dataset(self, X: np.ndarray, Y: np.ndarray) -> None:
        """Replace the dataset by the last ``capacity`` rows of ``(X, Y)`` (no selection policy) and refactor."""
        cap = self._config.capacity
        X, Y = X[-cap:], Y[-cap:]
        self._allocate()
        m = X.shape[0]
        Z = X * self._zscale
        self._X_raw[:m], self._Y_raw[:m], self._Z[:m] = X, Y, Z
        self._zz[:m] = (Z * Z).sum(1)
        self._sync_derived()
        self._Ys[:m] = Y / self._out_scale
        self._n = m
        self._refactor()
