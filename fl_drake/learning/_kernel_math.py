"""Private numerical helpers for :mod:`fl_drake.learning.gaussian_process` (numpy/scipy only)."""

from __future__ import annotations

import math

import numpy as np
from scipy.linalg import LinAlgError, cho_factor, cho_solve, lapack
from scipy.optimize import minimize

_LOG_2PI = math.log(2.0 * math.pi)


def _as_vector(value: object, size: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float vector of shape ``(size,)`` or raise ``ValueError``."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != (size,):
        raise ValueError(f"{name} must have shape ({size},), received shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite, received {arr}")
    return arr


def _as_matrix(value: object, cols: int, name: str, rows: int | None = None) -> np.ndarray:
    """Return ``value`` as a finite float matrix of shape ``(rows, cols)`` or raise ``ValueError``."""
    arr = np.asarray(value, dtype=float)
    if arr.ndim != 2 or arr.shape[1] != cols or (rows is not None and arr.shape[0] != rows):
        expected = f"({'m' if rows is None else rows}, {cols})"
        raise ValueError(f"{name} must have shape {expected}, received shape {arr.shape}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} must be finite")
    return arr


def _positive_scale(value: object, size: int, name: str) -> np.ndarray:
    """Validate an optional per-dimension scale (positive, finite); ``None`` gives ones."""
    if value is None:
        return np.ones(size)
    arr = _as_vector(value, size, name)
    if not (arr > 0.0).all():
        raise ValueError(f"{name} must be > 0 elementwise, received {arr}")
    return arr.copy()


def _sq_dist(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Squared Euclidean distances ``(nA, nB)`` between rows of ``A`` and ``B`` (clipped at 0)."""
    d2 = (A * A).sum(1)[:, None] + (B * B).sum(1)[None, :] - 2.0 * (A @ B.T)
    np.maximum(d2, 0.0, out=d2)
    return d2


def _cholesky_with_jitter(A: np.ndarray, jitter: float) -> tuple[np.ndarray, bool]:
    """Cholesky factor (scipy ``cho_factor`` form) of ``A``, adding growing diagonal jitter if needed.

    Parameters
    ----------
    A : numpy.ndarray
        Symmetric positive (semi)definite matrix, shape ``(n, n)``; not modified.
    jitter : float
        First extra diagonal tried after a failed factorisation (``>= 1e-12`` is used).
    """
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


def _spd_inverse(A: np.ndarray, jitter: float) -> np.ndarray:
    """Inverse ``(n, n)`` (full, symmetric) of the SPD matrix ``A`` via LAPACK ``potrf``/``potri``.

    Growing diagonal jitter (starting at ``max(jitter, 1e-12)`` times the mean diagonal) is added if the
    factorisation fails. ``A`` is not modified.
    """
    eps = 0.0
    scale = max(1.0, float(np.mean(np.diag(A))))
    for _ in range(13):
        c, info = lapack.dpotrf(A + eps * np.eye(A.shape[0]) if eps else A, lower=1, clean=0)
        if info == 0:
            inv, info = lapack.dpotri(c, lower=1)
            if info == 0:
                inv = np.tril(inv)
                return inv + np.tril(inv, -1).T
        eps = max(jitter, 1e-12) * scale if eps == 0.0 else 10.0 * eps
    raise LinAlgError("kernel matrix is not positive definite even with large jitter")


def _neg_log_marginal_likelihood(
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
    K = sf2 * np.exp(-0.5 * _sq_dist(S, S))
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


def _maximise_log_marginal_likelihood(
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

    ``bounds`` are positive ``(low, high)`` pairs for the lengthscales, the signal and the noise variance;
    ``theta0`` (clipped into the bounds) is the first start, then ``n_restarts`` log-uniform random starts.
    """
    d = Z.shape[1]
    pairs = []
    for name, bnd in zip(
        ("lengthscale_bounds", "signal_variance_bounds", "noise_variance_bounds"), bounds, strict=True
    ):
        try:
            lo, hi = (float(v) for v in bnd)
        except (TypeError, ValueError) as err:
            raise ValueError(f"{name} must be a (low, high) pair, received {bnd!r}") from err
        if not (0.0 < lo <= hi and math.isfinite(hi)):
            raise ValueError(f"{name} must satisfy 0 < low <= high < inf, received {bnd!r}")
        pairs += [(math.log(lo), math.log(hi))] * (d if name == "lengthscale_bounds" else 1)
    lo, hi = np.array(pairs).T
    rng = np.random.default_rng(seed)
    starts = [np.clip(theta0, lo, hi)] + [rng.uniform(lo, hi) for _ in range(int(n_restarts))]
    best = None
    for start in starts:
        res = minimize(
            _neg_log_marginal_likelihood,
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
