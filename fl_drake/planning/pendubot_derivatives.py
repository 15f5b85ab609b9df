"""Vectorised closed-form Pendubot / acrobot dynamics with analytic Jacobians, for many points at once (floats only).

The model is the one of :class:`~fl_drake.planning.residual_dynamics.PendubotDynamics` (same equations, see its
module docstring), evaluated on ``m`` points in one call: every function takes states ``X`` of shape ``(m, 4)``
= (q1, q2, q̇1, q̇2) [rad, rad/s] and inputs ``U`` of shape ``(m,)`` and returns values and Jacobians with the
leading point axis. The learned residuals enter with their posterior mean and its analytic gradient
(``OnlineGaussianProcess.mean_gradient``). The actuated joint is the model's ``actuated_joint`` (0 = shoulder, the
Pendubot; 1 = elbow, the acrobot, whose passive-row inertia M_uu = M11(q2) contributes its own q2 partials); inputs U
(torque or q̈_a) and the residuals' last input refer to that joint.

Used by the collocation transcription (:mod:`fl_drake.planning.transcription`), which needs f, ∂f/∂x, ∂f/∂u and
τ, ∂τ/∂x, ∂τ/∂u at every knot, collocation midpoint and torque sub-point per solver iteration.
"""

from __future__ import annotations

import numpy as np

from fl_drake.learning.basis_gp import BasisGaussianProcess
from fl_drake.learning.gaussian_process import OnlineGaussianProcess
from fl_drake.planning.residual_dynamics import PendubotDynamics

__all__ = [
    "gp_mean_and_jacobian",
    "pfl_dynamics_and_jacobians",
    "pfl_torque_and_jacobians",
    "pfl_torque_values",
    "torque_dynamics_and_jacobians",
]


def _batched_gradient(gp: OnlineGaussianProcess, Z: np.ndarray) -> np.ndarray | None:
    """``(m, p, d)`` mean Jacobians from a batched ``gp.mean_gradient`` if the GP offers one, else None."""
    try:
        jac = np.asarray(gp.mean_gradient(Z), dtype=float)
    except (ValueError, TypeError):
        return None
    return jac if jac.shape == (Z.shape[0], gp.output_dim, gp.input_dim) else None


def gp_mean_and_jacobian(gp: OnlineGaussianProcess, Z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Posterior mean and its Jacobian of a single-output GP at ``m`` points.

    Parameters
    ----------
    gp : OnlineGaussianProcess
        A GP with ``output_dim == 1``.
    Z : numpy.ndarray
        ``(m, d)`` query points in the GP's original input units.

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray]
        Mean ``(m,)`` (output units) and Jacobian ``(m, d)`` (output units per input unit).

    Notes
    -----
    Uses the GP's batched ``predict_with_gradient`` (one kernel evaluation) when it has one; otherwise a batched
    ``predict`` and the batched ``mean_gradient`` of shape ``(m, p, d)``, or ``mean_gradient`` point by point.
    """
    Z = np.ascontiguousarray(Z, dtype=float)
    if gp.n_samples == 0 and not isinstance(gp, BasisGaussianProcess):  # a basis predicts without samples
        return np.zeros(Z.shape[0]), np.zeros(Z.shape)
    combined = getattr(gp, "predict_with_gradient", None)
    if combined is not None and Z.shape[0] > 1:
        mean, jac = combined(Z)
        return np.asarray(mean, dtype=float)[:, 0], np.asarray(jac, dtype=float)[:, 0, :]
    mean = np.asarray(gp.predict(Z), dtype=float).reshape(Z.shape[0], -1)[:, 0]
    jac = _batched_gradient(gp, Z) if Z.shape[0] > 1 else None
    if jac is None:
        jac = np.array([gp.mean_gradient(z)[0] for z in Z]).reshape(Z.shape)
    else:
        jac = jac[:, 0, :]
    return mean, jac


class _Terms:
    """M̄, n̄, M_au, M_uu, n_u and their partial derivatives at m states, from a PendubotDynamics (a = its actuated
    joint, u the passive one; every mass term depends on q2 only, so its partials are the column ∂/∂q2)."""

    def __init__(self, dynamics: PendubotDynamics, X: np.ndarray) -> None:
        p = dynamics.params
        j1 = p.I1 + p.m1 * p.lc1**2
        j2 = p.I2 + p.m2 * p.lc2**2
        h = p.m2 * p.l1 * p.lc2
        g1 = (p.m1 * p.lc1 + p.m2 * p.l1) * p.gravity
        g2 = p.m2 * p.lc2 * p.gravity
        q1, q2, v1, v2 = X[:, 0], X[:, 1], X[:, 2], X[:, 3]
        s1, c1, s2, c2 = np.sin(q1), np.cos(q1), np.sin(q2), np.cos(q2)
        s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
        m = X.shape[0]
        m_11 = j1 + j2 + p.m2 * p.l1**2 + 2.0 * h * c2
        self.m_au = j2 + h * c2
        dm_au = np.zeros((m, 4))
        dm_au[:, 1] = -h * s2
        w = 2.0 * v1 * v2 + v2 * v2
        n_1 = -h * s2 * w + g1 * s1 + g2 * s12 + p.b1 * v1
        n_2 = h * s2 * v1 * v1 + g2 * s12 + p.b2 * v2
        dn_1 = np.column_stack([g1 * c1 + g2 * c12, -h * c2 * w + g2 * c12, -2.0 * h * s2 * v2 + p.b1,
                                -2.0 * h * s2 * (v1 + v2)])
        dn_2 = np.column_stack([g2 * c12, h * c2 * v1 * v1 + g2 * c12, 2.0 * h * s2 * v1, np.full(m, p.b2)])
        self.dm_au = dm_au
        if dynamics.actuated_joint == 0:  # Pendubot: M_uu = J2 is constant
            self.m_uu, self.dm_uu = j2, None
            self.n_u, dn_a, self.dn_u = n_2, dn_1, dn_2
            self.m_bar = m_11 - self.m_au**2 / j2
            self.n_bar = n_1 - self.m_au * self.n_u / j2
            dm_bar = np.zeros((m, 4))
            dm_bar[:, 1] = -2.0 * h * s2 * (1.0 - self.m_au / j2)
            self.dm_bar = dm_bar
            self.dn_bar = dn_a - (dm_au * self.n_u[:, None] + self.m_au[:, None] * self.dn_u) / j2
            return
        # acrobot: M_aa = J2 constant, M_uu = M11(q2)
        self.m_uu = m_11
        self.dm_uu = np.zeros((m, 4))
        self.dm_uu[:, 1] = -2.0 * h * s2
        self.n_u, dn_a, self.dn_u = n_1, dn_2, dn_1
        ratio = self.m_au / m_11
        self.m_bar = j2 - self.m_au * ratio
        self.n_bar = n_2 - ratio * self.n_u
        dratio = (dm_au - ratio[:, None] * self.dm_uu) / m_11[:, None]  # ∂(M_au / M_uu)
        self.dm_bar = -(dm_au * ratio[:, None] + self.m_au[:, None] * dratio)
        self.dn_bar = dn_a - (dratio * self.n_u[:, None] + ratio[:, None] * self.dn_u)


def _plus_residual(gp: OnlineGaussianProcess | None, X: np.ndarray, A: np.ndarray, value: np.ndarray,
                   d_x: np.ndarray, d_a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """value + ε(x, a) and its partials ∂/∂x (m, 4), ∂/∂a (m,), ε the posterior mean of ``gp`` (none if None)."""
    if gp is None:
        return value, d_x, d_a
    mean, jac = gp_mean_and_jacobian(gp, np.column_stack([X, A]))
    return value + mean, d_x + jac[:, :4], d_a + jac[:, 4]


def _passive(dynamics: PendubotDynamics, terms: _Terms, X: np.ndarray, A: np.ndarray):
    """q̈_u = −(n_u + M_au a)/M_uu + ε_u(x, a) and its partials (m,), (m, 4), (m,) for actuated accelerations a."""
    m_uu = terms.m_uu
    qdd_u = -(terms.n_u + terms.m_au * A) / m_uu
    if terms.dm_uu is None:
        d_x = -(terms.dn_u + terms.dm_au * A[:, None]) / m_uu
    else:
        d_x = -(terms.dn_u + terms.dm_au * A[:, None] + qdd_u[:, None] * terms.dm_uu) / m_uu[:, None]
    d_a = -terms.m_au / m_uu
    return _plus_residual(dynamics.residual, X, A, qdd_u, d_x, d_a)


def _state_derivative(
    X: np.ndarray, qdd_a: np.ndarray, qdd_u: np.ndarray, da_x: np.ndarray | None, du_x: np.ndarray,
    da_u: np.ndarray | float, du_u: np.ndarray, actuated: int = 0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ẋ = (q̇1, q̇2, q̈1, q̈2) (m, 4) and its Jacobians (m, 4, 4), (m, 4) from the actuated and passive accelerations'
    partials (rows 2 + ``actuated`` and 3 − ``actuated``).

    ``da_x`` None: q̈_a does not depend on x; ``da_u`` may be a scalar.
    """
    m = X.shape[0]
    ra, ru = 2 + actuated, 3 - actuated
    F = np.column_stack([X[:, 2], X[:, 3], qdd_a, qdd_u] if actuated == 0 else [X[:, 2], X[:, 3], qdd_u, qdd_a])
    Fx = np.zeros((m, 4, 4))
    Fx[:, 0, 2] = 1.0
    Fx[:, 1, 3] = 1.0
    if da_x is not None:
        Fx[:, ra, :] = da_x
    Fx[:, ru, :] = du_x
    Fu = np.zeros((m, 4))
    Fu[:, ra] = da_u
    Fu[:, ru] = du_u
    return F, Fx, Fu


def _as_points(X: np.ndarray, U: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    X = np.asarray(X, dtype=float)
    U = np.asarray(U, dtype=float).reshape(-1)
    if X.ndim != 2 or X.shape[1] != 4 or U.shape[0] != X.shape[0]:
        raise ValueError(f"X, U: expected shapes (m, 4) and (m,), received {X.shape} and {U.shape}")
    return X, U


def pfl_dynamics_and_jacobians(
    dynamics: PendubotDynamics, X: np.ndarray, U: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ẋ = f(x, u) under an exact collocated PFL (q̈_a = u, q̈_u = q̈_u^pred(u) + ε_u) and its Jacobians.

    Parameters
    ----------
    dynamics : PendubotDynamics
        The model (nominal parameters and optional ε_u).
    X : numpy.ndarray
        ``(m, 4)`` states.
    U : numpy.ndarray
        ``(m,)`` actuated accelerations [rad/s²].

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray, numpy.ndarray]
        f ``(m, 4)``, ∂f/∂x ``(m, 4, 4)``, ∂f/∂u ``(m, 4)``.
    """
    X, U = _as_points(X, U)
    terms = _Terms(dynamics, X)
    qdd_u, d_x, d_u = _passive(dynamics, terms, X, U)
    return _state_derivative(X, U, qdd_u, None, d_x, 1.0, d_u, dynamics.actuated_joint)


def torque_dynamics_and_jacobians(
    dynamics: PendubotDynamics, X: np.ndarray, U: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ẋ = f(x, τ) with q̈_a = M̄⁻¹(τ − n̄) (nominal actuated row) and q̈_u = q̈_u^pred(q̈_a) + ε_u; Jacobians.

    Parameters
    ----------
    dynamics : PendubotDynamics
        The model (nominal parameters and optional ε_u).
    X : numpy.ndarray
        ``(m, 4)`` states.
    U : numpy.ndarray
        ``(m,)`` torques on the actuated joint [N·m].

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray, numpy.ndarray]
        f ``(m, 4)``, ∂f/∂x ``(m, 4, 4)``, ∂f/∂τ ``(m, 4)``.
    """
    X, U = _as_points(X, U)
    terms = _Terms(dynamics, X)
    qdd_a = (U - terms.n_bar) / terms.m_bar
    da_x = -(terms.dn_bar + terms.dm_bar * qdd_a[:, None]) / terms.m_bar[:, None]
    da_u = 1.0 / terms.m_bar
    qdd_u, du_x, du_a = _passive(dynamics, terms, X, qdd_a)
    return _state_derivative(X, qdd_a, qdd_u, da_x, du_x + du_a[:, None] * da_x, da_u, du_a * da_u,
                             dynamics.actuated_joint)


def pfl_torque_and_jacobians(
    dynamics: PendubotDynamics, X: np.ndarray, U: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Collocated PFL torque τ = M̄(q) u + n̄(q, q̇) + ε_a(q, q̇, u) and its Jacobians.

    Parameters
    ----------
    dynamics : PendubotDynamics
        The model (nominal parameters and optional ``actuated_residual`` ε_a).
    X : numpy.ndarray
        ``(m, 4)`` states.
    U : numpy.ndarray
        ``(m,)`` actuated accelerations [rad/s²].

    Returns
    -------
    tuple[numpy.ndarray, numpy.ndarray, numpy.ndarray]
        τ ``(m,)`` [N·m], ∂τ/∂x ``(m, 4)``, ∂τ/∂u ``(m,)``.
    """
    X, U = _as_points(X, U)
    terms = _Terms(dynamics, X)
    tau = terms.m_bar * U + terms.n_bar
    d_x = terms.dm_bar * U[:, None] + terms.dn_bar
    d_u = terms.m_bar.copy()
    return _plus_residual(dynamics.actuated_residual, X, U, tau, d_x, d_u)


def pfl_torque_values(dynamics: PendubotDynamics, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """Collocated PFL torque τ = M̄(q) u + n̄(q, q̇) + ε_a(q, q̇, u) at m points, values only (m,) [N·m].

    Parameters
    ----------
    dynamics : PendubotDynamics
        The model (nominal parameters and optional ``actuated_residual`` ε_a).
    X : numpy.ndarray
        ``(m, 4)`` states.
    U : numpy.ndarray
        ``(m,)`` actuated accelerations [rad/s²].
    """
    X, U = _as_points(X, U)
    m_bar, n_bar = dynamics.reduced_actuated_terms(X.T)
    tau = m_bar * U + n_bar
    gp = dynamics.actuated_residual
    if gp is not None and gp.n_samples:
        tau = tau + np.asarray(gp.predict(np.column_stack([X, U])), dtype=float)[:, 0]
    return tau
