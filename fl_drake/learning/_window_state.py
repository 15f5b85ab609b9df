"""State of a :class:`~fl_drake.learning._sliding_inverse.SlidingWindowInverse`: copies, export and restore
(private module, numpy only).

:class:`WindowStateMixin` pickles and deep-copies the window (data buffers and counters; the work buffers and their
views are rebuilt), exports the base matrix ``B`` and the deferred pairs of ``Kinv = B + sum_j (c_j c_j' - a_j a_j')``
and restores the window from such an export bit-identically (or refactors it from the samples alone).
"""

from __future__ import annotations

from typing import Self

import numpy as np


class WindowStateMixin:
    """State methods of :class:`~fl_drake.learning._sliding_inverse.SlidingWindowInverse`.

    They read and write the buffers and counters documented there, and call its ``__init__``, ``flush`` and
    ``refactor``. The deferred-pair buffer ``_C`` has ``2 * PENDING`` columns.
    """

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
        np.subtract(self.log_sf2, self.hzz, out=self.ZC[:, -2])
        self.n, self.head, self.since_refactor, self.pending = state["counters"]

    def __deepcopy__(self, memo: dict) -> Self:
        """Independent copy of the samples, ``Kinv``, ``alpha`` and counters (fresh work buffers)."""
        cls = type(self)
        new = cls.__new__(cls)
        new.__setstate__(self.__getstate__())
        return new

    def base_matrix(self) -> np.ndarray:
        """The ``(n, n)`` symmetric base ``B`` in slot order (a new array, lower triangle mirrored)."""
        n = self.n
        low = np.tril(self.kinv[:n, :n])
        return low + np.tril(low, -1).T

    def pending_pairs(self) -> np.ndarray:
        """``(n, 2 * pending)`` columns ``a_1, c_1, a_2, c_2, ...`` of the deferred pairs (a copy)."""
        return self._C[: self.n, : 2 * self.pending].copy()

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
        np.subtract(self.log_sf2, self.hzz, out=self.ZC[:, -2])
        self.n, self.head, self.since_refactor, self.pending = m, head, since_refactor, 0
        if base is None:
            self.refactor()
            return
        self.kinv[:m, :m] = base
        self.alpha[:m] = alpha
        width = self._C.shape[1]  # 2 * PENDING
        r2 = 0 if pairs is None else pairs.shape[1]
        while r2:
            step = min(r2, width)
            self._C[:m, :step] = pairs[:, :step]
            self.pending = step // 2
            if 2 * self.pending == width:
                self.flush()
            pairs, r2 = pairs[:, step:], r2 - step
