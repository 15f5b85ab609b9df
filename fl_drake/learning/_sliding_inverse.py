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

Pickling, copies, the export of ``B`` and the pairs, and :meth:`~SlidingWindowInverse.restore` are inherited from
:class:`~fl_drake.learning._window_state.WindowStateMixin`.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import blas

from fl_drake.learning._kernel_math import se_kernel_lower, spd_inverse_lower
from fl_drake.learning._window_state import WindowStateMixin

PENDING = 4  # deferred rank-2 pairs per dsyr2k flush (in the 1 kHz iiwa loop at n = 200: 4 beat 8 by ~10 us/step)
_dsymv = blas.dsymv
_dgemv = blas.dgemv
_dsymm = blas.dsymm
_dsyr2k = blas.dsyr2k
_dgemm = blas.dgemm
_daxpy = blas.daxpy
_ddot = np.dot


class SlidingWindowInverse(WindowStateMixin):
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
        ``|z|^2``, ``0.5 |z|^2`` and scaled targets; rows ``[:n]`` are occupied. Written only by this class. ``Z`` is
        the first ``d`` columns of ``ZC = [Z | log sf2 − hzz | 1]`` (one product gives a kernel row's exponent).
    zq : numpy.ndarray
        ``(d,)`` scaled-query buffer, the first ``d`` entries of ``[zq, 1, −|zq|²/2]`` (see :meth:`kernel_row`).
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
        self.ZC = np.ones((cap, d + 2))
        self.ZC[:, d] = self.log_sf2
        self.Z = self.ZC[:, :d]  # a view
        self.zz = np.zeros(cap)
        self.hzz = np.zeros(cap)
        self._zaug = np.ones(d + 2)
        self.zq = self._zaug[:d]  # a view: kernel_row(zq, ...) needs no copy
        self.ys = np.zeros(p)  # scaled-target buffer of the caller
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
        # Work buffers of a slide: U = [e_i, k, k_q] (the evicted slot's unit vector, the new sample's kernel row,
        # a query's kernel row) and V = Kinv [e_i, k] = [b, v] (the deferred pairs' part of both in one product).
        self._U = np.zeros((cap, 3), order="F")
        self._U2 = self._U[:, :2]
        self._k, self._kq = self._U[:, 1], self._U[:, 2]  # kernel-row work buffers
        self._rows = self._U[:, 1:3].T  # (2, capacity) C-contiguous: the new sample's and the query's rows
        self._marked = 0  # the slot whose entry of U[:, 0] is 1 (or 0 before the first slide)
        self._V = np.zeros((cap, 2), order="F")
        self._b, self._v = self._V[:, 0], self._V[:, 1]
        self._T = np.zeros((2 * PENDING, 2))
        self._Cr = [self._C[:, :2 * r] for r in range(PENDING + 1)]  # the deferred pairs, r at a time
        self._Tr = [self._T[:2 * r] for r in range(PENDING + 1)]
        self._sign_column = self._sign[:, None].copy()
        self._braw = np.zeros(cap)  # column i of the base B
        self._pair_z = np.ones((2, d + 2))  # rows [z, 1, −|z|²/2] of the new sample and of the query
        self.pair_zx, self.pair_zq = self._pair_z[0, :d], self._pair_z[1, :d]
        self._dz = np.zeros(d)
        self._R = np.zeros((2, p))
        self._w = np.zeros(cap)

    # ------------------------------------------------------------------ reads
    def kernel_row(self, z: np.ndarray, zz: float) -> np.ndarray:
        """``k(z, Z[:n])`` written into a work buffer; returns that ``(n,)`` view (valid until the next call).

        ``z`` may be :attr:`zq` itself (no copy). The exponent ``log sf2 − |z − z_i|² / 2`` is
        ``[z_i, log sf2 − |z_i|²/2, 1] · [z, 1, −|z|²/2]``: one product with ``ZC``.
        """
        n = self.n
        if z is not self.zq:
            self.zq[:] = z
        self._zaug[-1] = -0.5 * zz
        if n == self.capacity:
            k = self._k
            _ddot(self.ZC, self._zaug, out=k)
        else:
            k = self._k[:n]
            _ddot(self.ZC[:n], self._zaug, out=k)
        np.minimum(k, self.log_sf2, out=k)  # squared distance >= 0 despite round-off
        return np.exp(k, out=k)

    def _add_pending_times(self, q: np.ndarray, out: np.ndarray) -> None:
        """``out += P @ q`` with ``P = sum_j (c_j c_j' - a_j a_j')`` (the deferred pairs); ``q`` ``(n,)``."""
        r2 = 2 * self.pending
        C, t = self._C[:, :r2], self._t[:r2]
        _ddot(C.T, q, out=t)
        t *= self._sign[:r2]
        _dgemv(1.0, C, t, 1.0, out, overwrite_y=1)

    def pair_kernel_rows(self) -> float:
        """Kernel rows of :attr:`pair_zx` (new sample) and :attr:`pair_zq` (query) against the full window at once.

        Written into the work buffers that :meth:`insert` and :meth:`query_mean` read; returns ``|zx|^2``.
        """
        pair = self._pair_z
        zz = float(_ddot(self.pair_zx, self.pair_zx))
        pair[0, -1], pair[1, -1] = -0.5 * zz, -0.5 * float(_ddot(self.pair_zq, self.pair_zq))
        rows = self._rows
        _ddot(pair, self.ZC.T, out=rows)
        np.minimum(rows, self.log_sf2, out=rows)  # squared distance >= 0 despite round-off
        np.exp(rows, out=rows)
        return zz

    @property
    def new_sample_row(self) -> np.ndarray:
        """The new sample's kernel row written by :meth:`pair_kernel_rows` (a work buffer, at capacity)."""
        return self._k

    def query_mean(self) -> np.ndarray:
        """Posterior mean (scaled units) at :attr:`pair_zq` after an :meth:`insert` of :attr:`pair_zx` at capacity.

        The query's kernel row from :meth:`pair_kernel_rows` is exact except in the slot the new sample took.
        """
        i = self.head - 1 if self.head else self.capacity - 1  # the new sample's slot
        dz = self._dz
        np.subtract(self.pair_zq, self.Z[i], out=dz)
        self._kq[i] = math.exp(self.log_sf2 - 0.5 * float(_ddot(dz, dz)))
        return _ddot(self._kq, self.alpha)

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

    def order(self) -> np.ndarray:
        """Slot indices of the samples, oldest first, ``(n,)``."""
        return (self.head + np.arange(self.n)) % self.capacity

    # ------------------------------------------------------------------ writes
    def _store(self, i: int, x: np.ndarray, y: np.ndarray, z: np.ndarray, zz: float, ys: np.ndarray) -> None:
        self.X[i], self.Y[i], self.Z[i], self.Ys[i] = x, y, z, ys
        self.zz[i] = zz
        self.hzz[i] = 0.5 * zz
        self.ZC[i, -2] = self.log_sf2 - 0.5 * zz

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
        self, x: np.ndarray, y: np.ndarray, z: np.ndarray, zz: float, ys: np.ndarray, k: np.ndarray,
        v: np.ndarray | None = None,
    ) -> None:
        """Add one sample (evicting the oldest at capacity), then refactor if ``refactor_every`` is reached.

        ``k = kernel_row(z, zz)`` (or the new sample's row of :meth:`pair_kernel_rows`) is overwritten; ``v`` =
        ``kinv_dot(k)`` is needed while filling (computed if None) and not read at capacity (the slide forms
        ``Kinv [e_i, k]`` itself).
        """
        if self.n < self.capacity:
            self._insert_filling(x, y, z, zz, ys, k, self.kinv_dot(k) if v is None else v)
        else:
            self._insert_sliding(x, y, z, zz, ys, k)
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

    def _insert_sliding(self, x, y, z, zz, ys, k) -> None:
        i = self.head
        self.head = i + 1 if i + 1 < self.capacity else 0
        B, alpha, U, V = self.kinv, self.alpha, self._U, self._V
        if k is not self._k:
            self._k[:] = k
            k = self._k
        U[self._marked, 0] = 0.0
        U[i, 0] = 1.0
        self._marked = i
        b, v, braw = self._b, self._v, self._braw
        braw[:i] = B[i, :i]  # column i of the symmetric base from its lower triangle (B e_i)
        braw[i:] = B[i:, i]
        b[:] = braw
        _dsymv(1.0, B, k, 0.0, v, lower=1, overwrite_y=1)  # B k (OpenBLAS dsymm packs B: slower here)
        pending = self.pending
        r2 = 2 * pending
        if pending:  # + P [e_i, k] with P = sum_j (c_j c_j' - a_j a_j')
            C, T = self._Cr[pending], self._Tr[pending]
            _ddot(C.T, self._U2, out=T)
            T *= self._sign_column[:r2]
            _dgemm(1.0, C, T, 1.0, V, overwrite_c=1)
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
        out = _dgemm(-1.0, V, R, 1.0, alpha, overwrite_c=1)  # alpha - b R[0] - v r, in place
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
