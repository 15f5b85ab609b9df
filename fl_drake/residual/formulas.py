"""The residual formulas of the method, in one place (numpy): what each GP learns, computed a posteriori.

Used alike by the online target systems (:class:`~fl_drake.residual.TorqueResidualTarget`,
:class:`~fl_drake.residual.ActuatedResidualTarget`) and by the offline samplers of whole trials
(:func:`fl_drake.experiments.actuated_residual_samples`, :func:`~fl_drake.experiments.passive_residual_samples`).

Fully actuated (paper eq. 10). Under τ = M̂(q)u + n̂(q, q̇) + ε a plant M q̈ + n = τ satisfies
``M̂(q)(u − q̈) + ε = ΔM(q) q̈ + Δn(q, q̇)``: the left side is computable after the step from the measured q̈ and the
u, ε that acted; the right side is the torque the nominal model misses. :func:`torque_residual`.

Underactuated, collocated (paper Sec. IV–V). Partition q = (q_a, q_u). With the nominal collocated terms
M̄ = M̂_aa − M̂_au M̂_uu⁻¹ M̂_ua and n̄ = n̂_a − M̂_au M̂_uu⁻¹ n̂_u (:func:`collocated_terms`), the true plant
obeys M̄ q̈_a + n̄ + Δ_a = τ_a, so

* ``Y_a = τ_a − M̄ q̈_a − n̄`` (:func:`actuated_residual`) is the actuated torque the nominal model misses; it equals
  ``M̄(u − q̈_a) + ε_a`` whenever τ_a = M̄u + n̄ + ε_a was applied unclipped, and stays exact when it was clipped;
* ``Y_u = q̈_u − q̈_u^pred`` with ``q̈_u^pred = −M̂_uu⁻¹(n̂_u + M̂_ua q̈_a)`` (:func:`passive_prediction`,
  :func:`passive_residual`) is the passive acceleration the nominal model misses.

Shapes: a single sample uses (n,) vectors and (n, n) matrices; the ``*_batch`` helpers take a leading sample axis.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "actuated_residual",
    "collocated_terms",
    "passive_prediction",
    "passive_residual",
    "torque_residual",
]


def torque_residual(mass_matrix: np.ndarray, u: np.ndarray, qddot: np.ndarray, eps: np.ndarray,
                    out: np.ndarray | None = None) -> np.ndarray:
    """``Y = M̂(q)(u − q̈) + ε`` [N·m]: the torque the nominal model missed over one step.

    Parameters
    ----------
    mass_matrix : numpy.ndarray
        ``(n, n)`` nominal M̂(q) at the sample's q [kg·m²], or ``(N, n, n)`` for N samples.
    u : numpy.ndarray
        ``(n,)`` (or ``(N, n)``) commanded acceleration that acted over the step [rad/s²].
    qddot : numpy.ndarray
        ``(n,)`` (or ``(N, n)``) measured acceleration of that step [rad/s²].
    eps : numpy.ndarray
        ``(n,)`` (or ``(N, n)``) learned correction that acted over the step [N·m].
    out : numpy.ndarray, optional
        ``(n,)`` buffer to write a single sample's result into (no copy on the hot path); it may be ``u`` or
        ``qddot`` itself, not ``eps``.

    Returns
    -------
    numpy.ndarray
        ``(n,)`` or ``(N, n)``.
    """
    if out is not None and np.ndim(mass_matrix) == 2:  # the hot path (one sample): no copy of ``out``
        np.dot(mass_matrix, np.subtract(u, qddot), out=out)
        out += eps
        return out
    if np.ndim(mass_matrix) == 3:
        return np.einsum("kij,kj->ki", mass_matrix, np.asarray(u) - np.asarray(qddot)) + eps
    return mass_matrix @ (u - qddot) + eps


def collocated_terms(mass_matrix: np.ndarray, bias: np.ndarray, actuated: np.ndarray, passive: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """The collocated terms ``(M̄, n̄)`` of a partitioned model.

    Parameters
    ----------
    mass_matrix : numpy.ndarray
        ``(n, n)`` M(q) [kg·m²].
    bias : numpy.ndarray
        ``(n,)`` n(q, q̇) = C(q, q̇)q̇ − τ_g(q) + damping [N·m].
    actuated, passive : numpy.ndarray
        Index arrays of the actuated (m) and passive (n − m) velocities.

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray]
        ``M̄ = M_aa − M_au M_uu⁻¹ M_ua`` ``(m, m)`` and ``n̄ = n_a − M_au M_uu⁻¹ n_u`` ``(m,)``.
    """
    a, p = np.asarray(actuated), np.asarray(passive)
    m_au = mass_matrix[a[:, None], p]
    if p.size == 1:  # one passive joint (the Pendubot, the acrobot): divisions, not two solves
        # dividing first rounds as the 1 × 1 solve does (bit for bit), so the results are those of the solves
        m_uu = mass_matrix[p[0], p[0]]
        m_bar = mass_matrix[a[:, None], a] - np.outer(m_au[:, 0], mass_matrix[p[0], a] / m_uu)
        n_bar = bias[a] - m_au[:, 0] * (bias[p[0]] / m_uu)
        return m_bar, n_bar
    solved = np.linalg.solve(mass_matrix[p[:, None], p], np.column_stack([mass_matrix[p[:, None], a], bias[p]]))
    m_bar = mass_matrix[a[:, None], a] - m_au @ solved[:, :-1]
    n_bar = bias[a] - m_au @ solved[:, -1]
    return m_bar, n_bar


def actuated_residual(tau_a: np.ndarray, m_bar: np.ndarray, qdd_a: np.ndarray, n_bar: np.ndarray) -> np.ndarray:
    """``Y_a = τ_a − M̄ q̈_a − n̄`` [N·m]: the actuated torque the nominal collocated model missed.

    Parameters
    ----------
    tau_a : numpy.ndarray
        ``(m,)`` joint torque applied over the step [N·m] (or ``(N, m)``).
    m_bar : numpy.ndarray
        ``(m, m)`` nominal M̄(q) [kg·m²] (or ``(N, m, m)``; for m = 1 also ``(N,)``).
    qdd_a : numpy.ndarray
        ``(m,)`` measured actuated acceleration [rad/s²] (or ``(N, m)``).
    n_bar : numpy.ndarray
        ``(m,)`` nominal n̄(q, q̇) [N·m] (or ``(N, m)``).
    """
    m_bar = np.asarray(m_bar)
    qdd_a = np.asarray(qdd_a)
    if m_bar.ndim == 3:
        return tau_a - np.einsum("kij,kj->ki", m_bar, qdd_a) - n_bar
    if m_bar.ndim == 1 and qdd_a.ndim == 2:  # N samples of a single actuator
        return tau_a - m_bar[:, None] * qdd_a - n_bar
    return tau_a - m_bar @ qdd_a - n_bar


def passive_prediction(mass_matrix: np.ndarray, bias: np.ndarray, qdd_a: np.ndarray, actuated: np.ndarray,
                       passive: np.ndarray) -> np.ndarray:
    """``q̈_u^pred = −M_uu⁻¹(n_u + M_ua q̈_a)`` [rad/s²]: the passive acceleration the nominal model predicts.

    Parameters
    ----------
    mass_matrix : numpy.ndarray
        ``(n, n)`` nominal M(q).
    bias : numpy.ndarray
        ``(n,)`` nominal n(q, q̇).
    qdd_a : numpy.ndarray
        ``(m,)`` actuated acceleration [rad/s²].
    actuated, passive : numpy.ndarray
        Index arrays.
    """
    p, a = passive, actuated
    rhs = bias[p] + mass_matrix[np.ix_(p, a)] @ qdd_a
    return -np.linalg.solve(mass_matrix[np.ix_(p, p)], rhs)


def passive_residual(qdd_u: np.ndarray, qdd_u_pred: np.ndarray) -> np.ndarray:
    """``Y_u = q̈_u − q̈_u^pred`` [rad/s²]: measured minus nominally predicted passive acceleration.

    Parameters
    ----------
    qdd_u : numpy.ndarray
        Measured passive acceleration(s) [rad/s²].
    qdd_u_pred : numpy.ndarray
        The nominal prediction at the same samples (:func:`passive_prediction`) [rad/s²].
    """
    return np.asarray(qdd_u) - np.asarray(qdd_u_pred)
