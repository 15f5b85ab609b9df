"""Numerical helpers of :mod:`fl_drake.learning.gaussian_process` (private module, public names inside; numpy/scipy).

Array checks raise ``ValueError("{owner}.{name}: expected ..., received ...")``, the form of
:mod:`fl_drake._validation`, with the shape or the offending entries of the array as the received value.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
from scipy.linalg import LinAlgError, blas, cho_factor, cho_solve, lapack
from scipy.optimize import minimize

from fl_drake._validation import fail

_LOG_2PI = math.log(2.0 * math.pi)
_ddot = np.dot


def array_error(owner: str, name: str, expected: str, received: str) -> ValueError:
    """The ``ValueError`` of an array check: ``"{owner}.{name}: expected {expected}, received {received}"``."""
    return ValueError(f"{owner}.{name}: expected {expected}, received {received}")


def _as_float_array(value: object, owner: str, name: str, expected: str) -> np.ndarray:
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        text = repr(value)
        raise array_error(owner, name, expected, text if len(text) <= 80 else text[:77] + "...") from None


def _non_finite(arr: np.ndarray) -> str:
    bad = np.argwhere(~np.isfinite(arr))
    where = ", ".join(str(tuple(int(i) for i in idx)) if arr.ndim > 1 else str(int(idx[0])) for idx in bad[:4])
    return f"non-finite entries at {where}{', ...' if len(bad) > 4 else ''}"


def as_vector(value: object, size: int, owner: str, name: str) -> np.ndarray:
    """``value`` as a finite float vector of shape ``(size,)``, else ``ValueError`` naming ``owner.name``."""
    arr = value if type(value) is np.ndarray and value.dtype == np.float64 else None
    if arr is None:
        arr = _as_float_array(value, owner, name, f"a finite array of shape ({size},)")
    if arr.shape != (size,):
        raise array_error(owner, name, f"a finite array of shape ({size},)", f"an array of shape {arr.shape}")
    # |arr|^2 is finite only if every entry is (the exact check runs only when it is not, e.g. on overflow)
    if not (math.isfinite(_ddot(arr, arr)) or np.isfinite(arr).all()):
        raise array_error(owner, name, f"a finite array of shape ({size},)", _non_finite(arr))
    return arr


def as_matrix(value: object, cols: int, owner: str, name: str, rows: int | None = None) -> np.ndarray:
    """``value`` as a finite float matrix of shape ``(rows, cols)`` (any number of rows if ``rows`` is None)."""
    expected = f"a finite array of shape ({'m' if rows is None else rows}, {cols})"
    arr = _as_float_array(value, owner, name, expected)
    if arr.ndim != 2 or arr.shape[1] != cols or (rows is not None and arr.shape[0] != rows):
        raise array_error(owner, name, expected, f"an array of shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise array_error(owner, name, expected, _non_finite(arr))
    return arr


def as_points(value: object, cols: int, owner: str, name: str) -> tuple[np.ndarray, bool]:
    """``(m, cols)`` finite float matrix of query points and whether ``value`` was a single ``(cols,)`` point."""
    arr = value if type(value) is np.ndarray and value.dtype == np.float64 else None
    if arr is None:
        arr = _as_float_array(value, owner, name, f"a finite array of shape ({cols},) or (m, {cols})")
    single = arr.ndim == 1
    if not (arr.ndim in (1, 2) and arr.shape[-1] == cols):
        raise array_error(owner, name, f"a finite array of shape ({cols},) or (m, {cols})",
                          f"an array of shape {arr.shape}")
    if not ((single and math.isfinite(_ddot(arr, arr))) or np.isfinite(arr).all()):
        raise array_error(owner, name, f"a finite array of shape ({cols},) or (m, {cols})", _non_finite(arr))
    return (arr[None, :] if single else arr), single


def positive_scale(value: object, size: int, owner: str, name: str) -> np.ndarray:
    """An optional per-dimension scale: ``None`` gives ones, else a finite ``(size,)`` array > 0 (a copy)."""
    if value is None:
        return np.ones(size)
    arr = as_vector(value, size, owner, name)
    if not (arr > 0.0).all():
        raise array_error(owner, name, f"a finite array of shape ({size},) with entries > 0", repr(arr))
    return arr.copy()


def sq_dist(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances ``(nA, nB)`` between rows of ``A`` and ``B`` (clipped at 0)."""
    d2 = (A * A).sum(1)[:, None] + (B * B).sum(1)[None, :] - 2.0 * (A @ B.T)
    np.maximum(d2, 0.0, out=d2)
    return d2


def se_kernel_lower(Z: np.ndarray, hzz: np.ndarray, log_sf2: float, out: np.ndarray) -> np.ndarray:
    """SE kernel matrix of the rows of ``Z`` written into the F-ordered ``(n, n)`` array ``out`` (lower triangle).

    ``k_ij = exp(log_sf2 + z_i . z_j - hzz_i - hzz_j)`` with ``hzz = 0.5 |z|^2``; the strict upper triangle of ``out``
    is left unspecified (LAPACK reads the lower one). Returns ``out``.
    """
    out = blas.dsyrk(1.0, Z, lower=1, c=out, overwrite_c=1)
    out -= hzz[:, None]
    out -= hzz[None, :]
    out += log_sf2
    np.minimum(out, log_sf2, out=out)  # squared distance >= 0 despite round-off
    np.exp(out, out=out)
    return out


def spd_inverse_lower(fill: Callable[[np.ndarray], None], n: int, jitter: float, out: np.ndarray | None = None
                      ) -> np.ndarray:
    """Inverse of an SPD matrix via LAPACK ``potrf``/``potri``, computed in place in an F-ordered ``(n, n)`` array.

    ``fill(A)`` writes the matrix (its lower triangle is read) into ``A`` (``out`` if given, else a new array). The
    returned array's lower triangle holds the inverse (the strict upper triangle is unspecified). If the
    factorisation fails, the matrix is filled again with growing diagonal jitter (starting at ``max(jitter, 1e-12)``
    times the mean diagonal) and the inversion retried.
    """
    A = np.empty((n, n), order="F") if out is None else out
    diag = np.diag_indices(n)
    eps = 0.0
    for _ in range(13):
        fill(A)
        if eps:
            A[diag] += eps
        else:
            scale = max(1.0, float(np.mean(A[diag])))
        c, info = lapack.dpotrf(A, lower=1, clean=0, overwrite_a=1)
        if info == 0:
            inv, info = lapack.dpotri(c, lower=1, overwrite_c=1)
            if info == 0:
                if inv is not A:  # pragma: no cover - only if LAPACK did not work in place
                    A[:] = inv
                return A
        eps = max(jitter, 1e-12) * scale if eps == 0.0 else 10.0 * eps
    raise LinAlgError("kernel matrix is not positive definite even with large jitter")


def _cholesky_with_jitter(A: np.ndarray, jitter: float) -> tuple[np.ndarray, bool]:
    """Cholesky factor (scipy ``cho_factor`` form) of ``A``, adding growing diagonal jitter if needed."""
    try:
        return cho_factor(A, lower=True, check_finite=False)
    except LinAlgError:
        pass
    eps = max(jitter, 1e-12) * max(1.0, float(np.mean(np.diag(A))))
    eye = np.eye(A.shape[0])
    for _ in range(12):
        try:
            return cho_factor(A + eps * eye, lower=True, check_finite=False)
        except LinAlgError:
            eps *= 10.0
    raise LinAlgError("kernel matrix is not positive definite even with large jitter")


def neg_log_marginal_likelihood(
    theta: np.ndarray, Z: np.ndarray, Y: np.ndarray, jitter: float
) -> tuple[float, np.ndarray]:
    """Negative log marginal likelihood and its gradient with respect to log-hyperparameters.

    Parameters
    ----------
    theta : numpy.ndarray
        ``(d + 2,)``: ``log(lengthscales)``, ``log(signal_variance)``, ``log(noise_variance)``.
    Z : numpy.ndarray
        ``(n, d)`` inputs already divided by the input scale (not by the lengthscales).
    Y : numpy.ndarray
        ``(n, p)`` targets already divided by the output scale.
    jitter : float
        Extra diagonal added to the kernel matrix.

    Returns
    -------
    tuple[float, numpy.ndarray]
        Value (summed over the ``p`` independent outputs) and gradient ``(d + 2,)``.
    """
    n, p = Y.shape
    d = Z.shape[1]
    ell = np.exp(theta[:d])
    sf2 = math.exp(theta[d])
    sn2 = math.exp(theta[d + 1])
    S = Z / ell
    K = sf2 * np.exp(-0.5 * sq_dist(S, S))
    A = K.copy()
    A[np.diag_indices(n)] += sn2 + jitter
    try:
        factor = _cholesky_with_jitter(A, jitter)
    except LinAlgError:
        return 1e25, np.zeros_like(theta)
    alpha = cho_solve(factor, Y, check_finite=False)
    logdet = 2.0 * np.log(np.diag(factor[0])).sum()
    nll = 0.5 * float((Y * alpha).sum()) + 0.5 * p * logdet + 0.5 * n * p * _LOG_2PI
    Ainv = cho_solve(factor, np.eye(n), check_finite=False)
    W = alpha @ alpha.T - p * Ainv  # d LML / d A  = 0.5 * W
    M = W * K
    row = M.sum(1)
    grad_ell = (S * S).T @ row - (S * (M @ S)).sum(0)  # 0.5 * sum_ij M_ij (s_ik - s_jk)^2, per k
    grad = np.empty_like(theta)
    grad[:d] = -grad_ell
    grad[d] = -0.5 * float(M.sum())
    grad[d + 1] = -0.5 * sn2 * float(np.trace(W))
    return nll, grad


def check_bounds(owner: str, name: str, value: object) -> tuple[float, float]:
    """A ``(low, high)`` pair with ``0 < low <= high < inf``."""
    expected = "a (low, high) pair of numbers with 0 < low <= high < inf"
    try:
        lo, hi = (float(v) for v in value)  # type: ignore[union-attr]
    except (TypeError, ValueError):
        raise fail(owner, name, expected, value) from None
    if isinstance(value, str | bytes) or not (0.0 < lo <= hi and math.isfinite(hi)):
        raise fail(owner, name, expected, value)
    return lo, hi


def maximise_log_marginal_likelihood(
    theta0: np.ndarray,
    Z: np.ndarray,
    Y: np.ndarray,
    jitter: float,
    bounds: tuple[tuple[float, float], tuple[float, float], tuple[float, float]],
    n_restarts: int,
    seed: int | np.random.Generator | None,
    maxiter: int,
) -> np.ndarray:
    """Multi-start bounded L-BFGS-B over log-hyperparameters; returns the best ``(d + 2,)`` log-parameters.

    ``bounds`` are checked positive ``(low, high)`` pairs for the lengthscales, the signal and the noise variance;
    ``theta0`` (clipped into the bounds) is the first start, then ``n_restarts`` log-uniform random starts.
    """
    d = Z.shape[1]
    pairs = []
    for i, (lo, hi) in enumerate(bounds):
        pairs += [(math.log(lo), math.log(hi))] * (d if i == 0 else 1)
    lo, hi = np.array(pairs).T
    rng = np.random.default_rng(seed)
    starts = [np.clip(theta0, lo, hi)] + [rng.uniform(lo, hi) for _ in range(n_restarts)]
    best = None
    for start in starts:
        res = minimize(
            neg_log_marginal_likelihood,
            start,
            args=(Z, Y, jitter),
            jac=True,
            method="L-BFGS-B",
            bounds=pairs,
            options={"maxiter": int(maxiter)},
        )
        if best is None or res.fun < best.fun:
            best = res
    return best.x
