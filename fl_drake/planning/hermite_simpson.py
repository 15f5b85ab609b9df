"""Hermite–Simpson collocation (as Drake's ``DirectCollocation``), vectorised over all intervals, with Jacobians.

Knots k = 0..N−1 at t_k = k h (equal steps h), states x_k, inputs u_k, knot derivatives f_k = f(x_k, u_k). On
interval k, with s = (t − t_k)/h ∈ [0, 1], the state is the cubic Hermite and the input the first-order hold ::

    x(s) = (2s³ − 3s² + 1) x_k + (s³ − 2s² + s) h f_k + (−2s³ + 3s²) x_k+1 + (s³ − s²) h f_k+1
    u(s) = (1 − s) u_k + s u_k+1

and the defect at the midpoint (s = 1/2: x_c = (x_k + x_k+1)/2 + h (f_k − f_k+1)/8, u_c = (u_k + u_k+1)/2) is ::

    d_k = −3 (x_k − x_k+1) / (2h) − (f_k + f_k+1)/4 − f(x_c, u_c)  (= ẋ(1/2) − f(x_c, u_c)).

Every Jacobian here is *local* to an interval: its last axis (11) is (h, x_k (4), u_k, x_k+1 (4), u_k+1), the order
in which :mod:`fl_drake.planning.transcription` lays out the decision variables.
"""

from __future__ import annotations

import numpy as np

__all__ = ["LOCAL_SIZE", "hermite_basis", "hermite_points", "hermite_values", "knot_blocks", "midpoint_defects"]

LOCAL_SIZE = 11
"""Local columns of an interval: (h, x_k, u_k, x_k+1, u_k+1)."""


def hermite_basis(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Cubic-Hermite weights (a0, a1, a2, a3) of (x_k, h f_k, x_k+1, h f_k+1) at s ∈ [0, 1], each of shape of ``s``.

    Parameters
    ----------
    s : numpy.ndarray
        Normalised times in the interval.
    """
    s = np.asarray(s, dtype=float)
    s2, s3 = s * s, s * s * s
    return 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2


def knot_blocks(Fx: np.ndarray, Fu: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local Jacobians of f_k and f_k+1 on every interval, each (N−1, r, 11).

    Parameters
    ----------
    Fx : numpy.ndarray
        (N, r, 4) ∂f/∂x at the knots.
    Fu : numpy.ndarray
        (N, r) ∂f/∂u at the knots.
    """
    G = np.concatenate([Fx, Fu[:, :, None]], axis=2)
    n, r = G.shape[0] - 1, G.shape[1]
    d0 = np.zeros((n, r, LOCAL_SIZE))
    d1 = np.zeros((n, r, LOCAL_SIZE))
    d0[:, :, 1:6] = G[:-1]
    d1[:, :, 6:11] = G[1:]
    return d0, d1


def hermite_points(
    h: float, X: np.ndarray, U: np.ndarray, F: np.ndarray, dF0: np.ndarray, dF1: np.ndarray, intervals: np.ndarray,
    s: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """States and inputs of the cubic-Hermite / first-order-hold interpolation at P points (interval k_p, s_p).

    Parameters
    ----------
    h : float
        Time step [s].
    X : numpy.ndarray
        (N, 4) knot states.
    U : numpy.ndarray
        (N,) knot inputs.
    F : numpy.ndarray
        (N, 4) knot derivatives f(x_k, u_k).
    dF0, dF1 : numpy.ndarray
        (N−1, 4, 11) local Jacobians of f_k and f_k+1 (:func:`knot_blocks`).
    intervals : numpy.ndarray
        (P,) interval index k_p of each point, in [0, N − 2].
    s : numpy.ndarray
        (P,) normalised time of each point in its interval, in [0, 1].

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray, numpy.ndarray, numpy.ndarray]
        States (P, 4), inputs (P,), their local Jacobians (P, 4, 11) and (P, 11).
    """
    k = np.asarray(intervals, dtype=int)
    s = np.asarray(s, dtype=float)
    a0, a1, a2, a3 = hermite_basis(s)
    X0, X1, F0, F1 = X[k], X[k + 1], F[k], F[k + 1]
    XS = a0[:, None] * X0 + (h * a1)[:, None] * F0 + a2[:, None] * X1 + (h * a3)[:, None] * F1
    US = (1.0 - s) * U[k] + s * U[k + 1]
    dXS = h * (a1[:, None, None] * dF0[k] + a3[:, None, None] * dF1[k])
    idx = np.arange(4)
    dXS[:, idx, 1 + idx] += a0[:, None]
    dXS[:, idx, 6 + idx] += a2[:, None]
    dXS[:, :, 0] += a1[:, None] * F0 + a3[:, None] * F1
    dUS = np.zeros((k.size, LOCAL_SIZE))
    dUS[:, 5] = 1.0 - s
    dUS[:, 10] = s
    return XS, US, dXS, dUS


def hermite_values(h: float, X: np.ndarray, U: np.ndarray, F: np.ndarray, times: np.ndarray
                   ) -> tuple[np.ndarray, np.ndarray]:
    """States (m, 4) and inputs (m,) of the interpolation at ``times`` (clamped to [0, (N − 1) h]), values only.

    Parameters
    ----------
    h : float
        Time step [s].
    X : numpy.ndarray
        (N, 4) knot states.
    U : numpy.ndarray
        (N,) knot inputs.
    F : numpy.ndarray
        (N, 4) knot derivatives.
    times : numpy.ndarray
        (m,) times [s].
    """
    n = X.shape[0]
    t = np.clip(np.asarray(times, dtype=float) / h, 0.0, n - 1.0)
    k = np.minimum(np.floor(t).astype(int), n - 2)
    s = t - k
    a0, a1, a2, a3 = hermite_basis(s)
    XS = a0[:, None] * X[k] + (h * a1)[:, None] * F[k] + a2[:, None] * X[k + 1] + (h * a3)[:, None] * F[k + 1]
    return XS, (1.0 - s) * U[k] + s * U[k + 1]


def midpoint_defects(
    h: float, X: np.ndarray, F: np.ndarray, dF0: np.ndarray, dF1: np.ndarray, Fc: np.ndarray, Fcx: np.ndarray,
    Fcu: np.ndarray, dXc: np.ndarray, dUc: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Hermite–Simpson defects d_k (N−1, 4) and their local Jacobians (N−1, 4, 11).

    Parameters
    ----------
    h : float
        Time step [s].
    X : numpy.ndarray
        (N, 4) knot states.
    F : numpy.ndarray
        (N, 4) knot derivatives.
    dF0, dF1 : numpy.ndarray
        (N−1, 4, 11) local Jacobians of f_k, f_k+1.
    Fc, Fcx, Fcu : numpy.ndarray
        f, ∂f/∂x, ∂f/∂u at the midpoints (x_c, u_c): (N−1, 4), (N−1, 4, 4), (N−1, 4).
    dXc, dUc : numpy.ndarray
        (N−1, 4, 11) and (N−1, 11) local Jacobians of x_c and u_c (:func:`hermite_points` at s = 1/2 of every
        interval).
    """
    X0, X1 = X[:-1], X[1:]
    defects = -1.5 * (X0 - X1) / h - 0.25 * (F[:-1] + F[1:]) - Fc
    jac = -0.25 * (dF0 + dF1) - np.einsum("nij,njk->nik", Fcx, dXc) - Fcu[:, :, None] * dUc[:, None, :]
    idx = np.arange(4)
    jac[:, idx, 1 + idx] -= 1.5 / h
    jac[:, idx, 6 + idx] += 1.5 / h
    jac[:, :, 0] += 1.5 * (X0 - X1) / h**2
    return defects, jac
