"""Sliding-window inverse ring buffer behind :class:`~fl_drake.learning.OnlineGaussianProcess` (private module).

:class:`SlidingWindowInverse` keeps at most ``capacity`` samples in slots and, over the ``n`` occupied slots,
``Kinv = (K + (noise_variance + jitter) I)^{-1}`` and ``alpha = Kinv @ Ys`` (K: squared-exponential kernel matrix of
the scaled inputs ``Z``).

*Filling* (``n < capacity``): bordering (block-inversion) update of the leading ``n x n`` block ``kinv[:n, :n]``,
kept exactly symmetric.

*Sliding* (window full): the oldest slot ``i`` is removed by a Schur-complement downdate and refilled by a bordering
update. With ``b = Kinv[:, i]``, ``v`` the bordering vector and ``s`` the Schur complement, the new inverse is
``Kinv + c c' - a a'`` (``a = b / sqrt(bii)``, ``c = v / sqrt(s)``) with row and column ``i`` replaced by ``w``
(``-v/s``, and ``1/s`` on the diagonal). The rank-2 terms are *deferred*: ``Kinv = B + sum_j (c_j c_j' - a_j a_j')``
with a base matrix ``B`` (lower triangle, Fortran order) and up to ``PENDING`` pairs, which products with ``Kinv``
apply in ``O(n * pairs)``. When ``PENDING`` pairs are collected, they are added to ``B`` by one BLAS-3 ``dsyr2k``
(``c c' - a a' = -0.5 (x y' + y x')``, ``x = a + c``, ``y = a - c``): at n = 500 about 11 us per step instead of
about 39 us for one ``dsyr2`` per step. Row and column ``i``: with ``P`` the older pairs, ``b = B[:, i] + P[:, i]``,
and since ``a a_i = b`` and ``c_i = 0`` the new ``Kinv[:, i] = B_new[:, i] + P[:, i] - b = B_new[:, i] - B[:, i]``;
writing ``B_new[:, i] = w + B[:, i]`` makes it ``w``. Everything is ``O(n^2)`` per sample and the matrix is read once
per step (``dsymv``).

Storage invariant: while ``n < capacity`` there are no pending pairs and ``kinv[:n, :n]`` is exactly symmetric; once
``n == capacity`` only the lower triangle of ``kinv`` (= ``B``) is meaningful.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import blas

from fl_drake.learning._kernel_math import se_kernel_lower, spd_inverse_lower

PENDING = 8  # deferred rank-2 pairs per dsyr2k flush (measured best at n = 200 and 500)
_dsymv = blas.dsymv
_dgemv = blas.dgemv
_dsymm = blas.dsymm
_dsyr2k = blas.dsyr2k
_dgemm = blas.dgemm
_daxpy = blas.daxpy
_ddot = np.dot


class SlidingWindowInverse:
    """Ring buffer of samples with the inverse regularised kernel matrix over them (SE kernel in scaled units).

    Parameters
    ----------
    capacity : int
        Number of slots (>= 1).
    input_dim, output_dim : int
        ``d`` and ``p``.
    signal_variance : float
        SE kernel prior variance (> 0), scaled output units squared.
    noise_variance, jitter : float
        Diagonal regularisation ``noise_variance + jitter`` (> 0 in total).
    refactor_every : int
        Number of insertions between full refactorisations (>= 1).

    Attributes
    ----------
    X, Y, Z, zz, hzz, Ys : numpy.ndarray
        Per slot: raw inputs ``(capacity, d)``, raw targets ``(capacity, p)``, scaled inputs ``z = x * zscale``,
        ``|z|^2``, ``0.5 |z|^2`` and scaled targets; rows ``[:n]`` are occupied. Written only by this class.
    kinv : numpy.ndarray
        ``(capacity, capacity)`` Fortran-ordered base matrix ``B``; see the module docstring.
    alpha : numpy.ndarray
        ``(capacity, p)``; ``alpha[:n] = Kinv @ Ys[:n]``.
    n, head, since_refactor, pending : int
        Occupied slots, slot of the oldest sample once full (0 while filling), insertions since the last refactor,
        deferred pairs.
    """

    def __init__(
        self,
        capacity: int,
        input_dim: int,
        output_dim: int,
        signal_variance: float,
        noise_variance: float,
        jitter: float,
        refactor_every: int,
    ) -> None:
        cap, d, p = capacity, input_dim, output_dim
        self.capacity, self.refactor_every = cap, refactor_every
        self.sf2 = signal_variance
        self.log_sf2 = math.log(signal_variance)
        self.noise_variance, self.jitter = noise_variance, jitter
        self.reg = noise_variance + jitter
        self.diag = signal_variance + self.reg
        self.tiny = 0.5 * self.reg  # smallest accepted Schur complement
        self.X = np.zeros((cap, d))
        self.Y = np.zeros((cap, p))
        self.Z = np.zeros((cap, d))
        self.zz = np.zeros(cap)
        self.hzz = np.zeros(cap)
        self.Ys = np.zeros((cap, p))
        self.kinv = np.zeros((cap, cap), order="F")
        self.alpha = np.zeros((cap, p), order="F")  # Fortran order: the sliding update is one in-place dgemm
        self.n = 0
        self.head = 0
        self.since_refactor = 0
        self.pending = 0
        self._C = np.zeros((cap, 2 * PENDING), order="F")  # columns a_1, c_1, a_2, c_2, ... of the deferred pairs
        self._Ccol = [self._C[:, j] for j in range(2 * PENDING)]
        self._sign = np.tile([-1.0, 1.0], PENDING)
        self._t = np.zeros(2 * PENDING)
        self._k = np.zeros(cap)  # kernel-row work buffer
        self._U = np.zeros((cap, 2), order="F")  # columns b (column i of Kinv) and v (bordering vector)
        self._b, self._v = self._U[:, 0], self._U[:, 1]
        self._braw = np.zeros(cap)  # column i of the base B
        self._R = np.zeros((2, p))
        self._w = np.zeros(cap)

    _STATE = ("X", "Y", "Z", "zz", "hzz", "Ys", "kinv", "alpha", "_C")

    def __getstate__(self) -> dict:
        """Pickle/copy state: parameters, the data buffers and counters (the work buffers and their views are
        rebuilt by :meth:`__setstate__`, so that they stay views of each other)."""
        params = (self.capacity, self.X.shape[1], self.Y.shape[1], self.sf2, self.noise_variance, self.jitter,
                  self.refactor_every)
        counters = (self.n, self.head, self.since_refactor, self.pending)
        return {"params": params, "counters": counters, **{name: getattr(self, name) for name in self._STATE}}

    def __setstate__(self, state: dict) -> None:
        self.__init__(*state["params"])
        for name in self._STATE:
            getattr(self, name)[:] = state[name]
        self.n, self.head, self.since_refactor, self.pending = state["counters"]

    def __deepcopy__(self, memo: dict) -> SlidingWindowInverse:
        """Independent copy of the samples, ``Kinv``, ``alpha`` and counters (fresh work buffers)."""
        new = SlidingWindowInverse.__new__(SlidingWindowInverse)
        new.__setstate__(self.__getstate__())
        return new

    # ------------------------------------------------------------------ reads
    def kernel_row(self, z: np.ndarray, zz: float) -> np.ndarray:
        """``k(z, Z[:n])`` written into a work buffer; returns that ``(n,)`` view (valid until the next call)."""
        n = self.n
        k = self._k[:n]
        _ddot(self.Z[:n], z, out=k)
        k -= self.hzz[:n]
        k += self.log_sf2 - 0.5 * zz  # k = log sf2 - |z - z_i|^2 / 2
        np.minimum(k, self.log_sf2, out=k)  # squared distance >= 0 despite round-off
        np.exp(k, out=k)
        return k

    def cross_kernel(self, Zq: np.ndarray) -> np.ndarray:
        """Kernel ``(m, n)`` between scaled queries ``Zq`` ``(m, d)`` and the samples (formula of :meth:`kernel_row`).

        The exponent ``log sf2 + z . z_i - |z_i|^2 / 2 - |z|^2 / 2`` is one matrix product of augmented arrays.
        """
        n = self.n
        m, d = Zq.shape
        Q = np.empty((m, d + 2))
        Q[:, :d] = Zq
        Q[:, d] = 1.0
        Q[:, d + 1] = np.einsum("ij,ij->i", Zq, Zq)
        Q[:, d + 1] *= -0.5
        S = np.empty((n, d + 2))
        S[:, :d] = self.Z[:n]
        np.subtract(self.log_sf2, self.hzz[:n], out=S[:, d])
        S[:, d + 1] = 1.0
        E = Q @ S.T
        np.minimum(E, self.log_sf2, out=E)  # squared distance >= 0 despite round-off
        return np.exp(E, out=E)

    def mean_and_gradient(self, Zq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Posterior mean ``(m, p)`` and ``d mean / d z`` ``(m, p, d)`` at scaled queries, scaled output units.

        ``d mean_o / d z = sum_i A_io k_i (z_i - z) = G_o - mean_o (z - c)`` with ``G_o = sum_i A_io k_i (z_i - c)``:
        mean and all ``G_o`` come from one matrix product; the centre ``c`` (mean of the samples) keeps the
        subtraction well conditioned far from the origin.
        """
        m, d = Zq.shape
        p = self.alpha.shape[1]
        n = self.n
        if n == 0:
            return np.zeros((m, p)), np.zeros((m, p, d))
        A = self.alpha[:n]
        Z = self.Z[:n]
        c = Z.mean(0)
        W = np.empty((n, p, d + 1))  # per output: A_o * (Z - c) and A_o
        np.multiply(A[:, :, None], (Z - c)[:, None, :], out=W[:, :, :d])
        W[:, :, d] = A
        GM = (self.cross_kernel(Zq) @ W.reshape(n, p * (d + 1))).reshape(m, p, d + 1)
        mean = GM[:, :, d]
        G = GM[:, :, :d]
        G -= mean[:, :, None] * (Zq - c)[:, None, :]
        return mean, G

    def _add_pending_times(self, q: np.ndarray, out: np.ndarray) -> None:
        """``out += P @ q`` with ``P = sum_j (c_j c_j' - a_j a_j')`` (the deferred pairs); ``q`` ``(n,)``."""
        r2 = 2 * self.pending
        C, t = self._C[:, :r2], self._t[:r2]
        _ddot(C.T, q, out=t)
        t *= self._sign[:r2]
        _dgemv(1.0, C, t, 1.0, out, overwrite_y=1)

    def kinv_dot(self, k: np.ndarray) -> np.ndarray:
        """``Kinv @ k`` for an ``(n,)`` vector; at capacity the result is a work buffer (valid until the next call)."""
        n = self.n
        if n < self.capacity:
            return _ddot(self.kinv[:n, :n].T, k)
        v = _dsymv(1.0, self.kinv, k, 0.0, self._v, lower=1, overwrite_y=1)
        if self.pending:
            self._add_pending_times(k, v)
        return v

    def kinv_right(self, M: np.ndarray) -> np.ndarray:
        """``M @ Kinv`` for an ``(m, n)`` matrix (a new array)."""
        n = self.n
        if n < self.capacity:
            return M @ self.kinv[:n, :n]
        out = _dsymm(1.0, self.kinv, M, side=1, lower=1)
        if self.pending:
            C = self._C[:, : 2 * self.pending]
            out += ((M @ C) * self._sign[: C.shape[1]]) @ C.T
        return out

    def base_matrix(self) -> np.ndarray:
        """The ``(n, n)`` symmetric base ``B`` in slot order (a new array, lower triangle mirrored)."""
        n = self.n
        low = np.tril(self.kinv[:n, :n])
        return low + np.tril(low, -1).T

    def pending_pairs(self) -> np.ndarray:
        """``(n, 2 * pending)`` columns ``a_1, c_1, a_2, c_2, ...`` of the deferred pairs (a copy)."""
        return self._C[: self.n, : 2 * self.pending].copy()

    def order(self) -> np.ndarray:
        """Slot indices of the samples, oldest first, ``(n,)``."""
        return (self.head + np.arange(self.n)) % self.capacity

    # ------------------------------------------------------------------ writes
    def _store(self, i: int, x: np.ndarray, y: np.ndarray, z: np.ndarray, zz: float, ys: np.ndarray) -> None:
        self.X[i], self.Y[i], self.Z[i], self.Ys[i] = x, y, z, ys
        self.zz[i] = zz
        self.hzz[i] = 0.5 * zz

    def flush(self) -> None:
        """Add the deferred pairs to the base matrix (one ``dsyr2k``); ``Kinv`` itself is unchanged."""
        r2 = 2 * self.pending
        if r2:
            A, C = self._C[:, 0:r2:2], self._C[:, 1:r2:2]
            out = _dsyr2k(-0.5, A + C, A - C, 1.0, self.kinv, lower=1, overwrite_c=1)
            if out is not self.kinv:  # pragma: no cover - only if the buffer lost Fortran order
                self.kinv[:] = out
            self.pending = 0

    def insert(
        self, x: np.ndarray, y: np.ndarray, z: np.ndarray, zz: float, ys: np.ndarray, k: np.ndarray, v: np.ndarray
    ) -> None:
        """Add one sample (evicting the oldest at capacity), then refactor if ``refactor_every`` is reached.

        ``k = kernel_row(z, zz)`` and ``v = kinv_dot(k)`` must be the current work buffers (both are overwritten).
        """
        if self.n < self.capacity:
            self._insert_filling(x, y, z, zz, ys, k, v)
        else:
            self._insert_sliding(x, y, z, zz, ys, k, v)
        self.since_refactor += 1
        if self.since_refactor >= self.refactor_every:
            self.refactor()

    def _insert_filling(self, x, y, z, zz, ys, k, v) -> None:
        n = self.n
        self._store(n, x, y, z, zz, ys)
        self.n = n + 1
        Kinv, alpha = self.kinv, self.alpha
        if n == 0:
            Kinv[0, 0] = 1.0 / self.diag
            alpha[0] = ys / self.diag
            return
        s = self.diag - float(_ddot(k, v))
        if not s > self.tiny:
            self.refactor()
            return
        r = (ys - _ddot(k, alpha[:n])) / s
        w = v / math.sqrt(s)
        Kinv[:n, :n] += np.outer(w, w)  # exactly symmetric
        Kinv[n, :n] = Kinv[:n, n] = v / -s
        Kinv[n, n] = 1.0 / s
        alpha[:n] -= np.outer(v, r)
        alpha[n] = r

    def _insert_sliding(self, x, y, z, zz, ys, k, v) -> None:
        i = self.head
        self.head = i + 1 if i + 1 < self.capacity else 0
        B, alpha, U = self.kinv, self.alpha, self._U
        if v is not self._v:
            self._v[:] = v
            v = self._v
        b, braw = self._b, self._braw
        braw[:i] = B[i, :i]  # column i of the symmetric base from its lower triangle
        braw[i:] = B[i:, i]
        b[:] = braw
        r2 = 2 * self.pending
        if r2:  # b = Kinv[:, i] = braw + P[:, i]
            C, t = self._C[:, :r2], self._t[:r2]
            np.multiply(C[i], self._sign[:r2], out=t)
            _dgemv(1.0, C, t, 1.0, b, overwrite_y=1)
        bii = float(b[i])
        ki = float(k[i])
        k[i] = 0.0  # the new point does not see the evicted one
        kb = float(_ddot(b, k))
        _daxpy(b, v, a=-(ki + kb / bii))  # v = (Kinv without slot i) @ k
        v[i] = 0.0
        s = self.diag - float(_ddot(k, v))
        if not s > self.tiny:
            self._store(i, x, y, z, zz, ys)
            self.refactor()
            return
        R = self._R
        np.multiply(alpha[i], 1.0 / bii, out=R[0])  # downdate: alpha without sample i = alpha - b R[0]
        r = R[1]
        _ddot(k, alpha, out=r)  # k[i] = 0, so k @ (alpha - b R[0]) = k @ alpha - kb R[0]
        r -= ys
        r -= kb * R[0]
        r *= -1.0 / s  # r = (ys - k @ alpha_downdated) / s
        out = _dgemm(-1.0, U, R, 1.0, alpha, overwrite_c=1)  # alpha - b R[0] - v r, in place
        if out is not alpha:  # pragma: no cover - only if the buffer lost Fortran order
            alpha[:] = out
        alpha[i] = r
        np.multiply(b, 1.0 / math.sqrt(bii), out=self._Ccol[r2])  # deferred pair a = b / sqrt(bii), c = v / sqrt(s)
        np.multiply(v, 1.0 / math.sqrt(s), out=self._Ccol[r2 + 1])
        self.pending += 1
        w = self._w  # row and column i of Kinv become w; the new pair's column i is -braw
        np.multiply(v, -1.0 / s, out=w)
        w[i] = 1.0 / s
        w += braw
        B[i, :i] = w[:i]
        B[i:, i] = w[i:]
        if self.pending == PENDING:
            self.flush()
        self._store(i, x, y, z, zz, ys)

    def refactor(self) -> None:
        """Recompute ``Kinv`` and ``alpha`` from scratch over the occupied slots (Cholesky, ``O(n^3)``)."""
        n = self.n
        self.since_refactor = 0
        self.pending = 0
        if n == 0:
            self.kinv[:] = 0.0
            self.alpha[:] = 0.0
            return
        full = n == self.capacity
        Z, hzz = self.Z[:n], self.hzz[:n]

        def fill(A: np.ndarray) -> None:
            se_kernel_lower(Z, hzz, self.log_sf2, A)
            A[np.diag_indices(n)] += self.reg

        inv = spd_inverse_lower(fill, n, self.jitter, self.kinv if full else None)  # in place at capacity
        if not full:
            self.kinv[:] = 0.0
            low = np.tril(inv)
            self.kinv[:n, :n] = low + np.tril(low, -1).T
        self.alpha[n:] = 0.0
        self.alpha[:n] = _dsymm(1.0, inv, self.Ys[:n], lower=1)

    def restore(
        self,
        X: np.ndarray,
        Y: np.ndarray,
        Z: np.ndarray,
        zz: np.ndarray,
        Ys: np.ndarray,
        base: np.ndarray | None,
        pairs: np.ndarray | None,
        alpha: np.ndarray | None,
        head: int = 0,
        since_refactor: int = 0,
    ) -> None:
        """Replace the contents by ``m <= capacity`` samples in slot order; refactor if ``base`` is None.

        ``base`` ``(m, m)`` symmetric, ``pairs`` ``(m, 2 r)`` (``r > 0`` only if ``m == capacity``) and ``alpha``
        ``(m, p)`` are copied as given (bit-identical restore); ``r >= PENDING`` pairs are flushed at once.
        """
        m = X.shape[0]
        for buf in (self.X, self.Y, self.Z, self.zz, self.Ys, self.alpha, self.kinv, self._C):
            buf[:] = 0.0
        self.X[:m], self.Y[:m], self.Z[:m], self.zz[:m], self.Ys[:m] = X, Y, Z, zz, Ys
        np.multiply(self.zz, 0.5, out=self.hzz)
        self.n, self.head, self.since_refactor, self.pending = m, head, since_refactor, 0
        if base is None:
            self.refactor()
            return
        self.kinv[:m, :m] = base
        self.alpha[:m] = alpha
        r2 = 0 if pairs is None else pairs.shape[1]
        while r2:
            step = min(r2, 2 * PENDING)
            self._C[:m, :step] = pairs[:, :step]
            self.pending = step // 2
            if self.pending == PENDING:
                self.flush()
            pairs, r2 = pairs[:, step:], r2 - step
