"""Least-squares refit of the Pendubot's (or acrobot's) planar base parameters from trial data (positions, torque).

The planar Pendubot dynamics (:mod:`fl_drake.planning.residual_dynamics`) are linear in six base parameters ::

    θ = (θ1, θ2, θ3, θ4, b1, b2) = (J1 + m2 l1², J2, m2 lc2, m1 lc1 + m2 l1, b1, b2),   J_i = I_i + m_i lc_i²,

with l1 and g known (kinematics and gravity are not learned): M11 = θ1 + θ2 + 2 l1 θ3 c2, M12 = θ2 + l1 θ3 c2,
M22 = θ2, and the gravity, Coriolis and damping terms are θ4 g s1, θ3 (g s12 ∓ l1 s2 ·), b_i q̇_i. Both rows of
M q̈ + n = τ e_a give one regressor row each (:func:`pendubot_regressor`): the actuated row against the torque that
was applied, the passive row against 0 -- for the Pendubot the shoulder row carries τ, for the acrobot the elbow row
(``actuated_joint=1``; the regressor is the same). The passive row alone fixes only ratios; the actuated row with
the known torque fixes the scale.

Why: a GP residual is local -- it corrects the model where the trials went -- while a 30 % error of the nominal
parameters changes the dynamics everywhere (for the DFKI C.0 robot the elbow's gravity term g·m2 lc2 / J2 alone is
off by up to 43 %), so the first re-planned swing-up leaves the data and fails again. One failed trial of 1.5–4 s
already fixes θ to a few per cent (measured: seeds 0–4 of the DFKI C.0 robot at 30 % mismatch, ideal encoder), after
which the GPs learn only what the rigid-body model cannot express (unmodelled friction, disturbances, the estimator's
bias). :func:`refit_parameters` returns a physical :class:`~fl_drake.models.PendubotParameters` with the fitted
planar dynamics (link masses are not identifiable on their own and are chosen as close to the previous model's as
the fitted θ allow).
"""

from __future__ import annotations

import numpy as np

from fl_drake.models import PendubotParameters

__all__ = ["BASE_PARAMETERS", "base_parameters", "parameters_from_base", "pendubot_regressor", "refit_parameters"]

BASE_PARAMETERS = ("J1 + m2 l1²", "J2", "m2 lc2", "m1 lc1 + m2 l1", "b1", "b2")
"""Names of θ, in order [kg·m², kg·m², kg·m, kg·m, N·m·s/rad, N·m·s/rad]."""


def base_parameters(params: PendubotParameters) -> np.ndarray:
    """θ (6,) of a Pendubot (see the module docstring).

    Parameters
    ----------
    params : PendubotParameters
        The model.
    """
    j1, j2 = params.pivot_inertias
    return np.array([j1 + params.m2 * params.l1**2, j2, params.m2 * params.lc2,
                     params.m1 * params.lc1 + params.m2 * params.l1, params.b1, params.b2])


def pendubot_regressor(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, l1: float, gravity: float) -> np.ndarray:
    """Y (2N, 6) with Y θ = (τ_1 … τ_N, 0 … 0): the actuated rows, then the passive rows.

    Parameters
    ----------
    q, qd, qdd : numpy.ndarray
        (N, 2) positions [rad], velocities [rad/s] and accelerations [rad/s²].
    l1 : float
        Length of link 1 [m].
    gravity : float
        [m/s²].
    """
    q1, q2 = q[:, 0], q[:, 1]
    v1, v2 = qd[:, 0], qd[:, 1]
    a1, a2 = qdd[:, 0], qdd[:, 1]
    c2, s2, s12 = np.cos(q2), np.sin(q2), np.sin(q1 + q2)
    n = q.shape[0]
    Y = np.zeros((2 * n, 6))
    Y[:n, 0] = a1
    Y[:n, 1] = a1 + a2
    Y[:n, 2] = l1 * (2.0 * c2 * a1 + c2 * a2 - s2 * (2.0 * v1 * v2 + v2 * v2)) + gravity * s12
    Y[:n, 3] = gravity * np.sin(q1)
    Y[:n, 4] = v1
    Y[n:, 1] = a1 + a2
    Y[n:, 2] = l1 * (c2 * a1 + s2 * v1 * v1) + gravity * s12
    Y[n:, 5] = v2
    return Y


def parameters_from_base(theta: np.ndarray, template: PendubotParameters) -> PendubotParameters | None:
    """A physical Pendubot with base parameters θ, masses as close to ``template``'s as θ allows (None if none).

    Parameters
    ----------
    theta : numpy.ndarray
        (6,) base parameters; the damping entries are clipped at 0 (the model's joint damping is passive).
    template : PendubotParameters
        l1, l2, torque limit, gravity and the preferred masses.
    """
    t1, t2, t3, t4, b1, b2 = (float(x) for x in theta)
    l1 = template.l1
    if not (t2 > 0.0 and t3 > 0.0):
        return None
    m2 = max(template.m2, t3 * t3 / t2)  # J2 >= m2 lc2²  ⇔  m2 >= (m2 lc2)² / J2
    j1, mr1 = t1 - m2 * l1**2, t4 - m2 * l1
    if not (j1 > 0.0 and mr1 > 0.0):
        return None
    m1 = max(template.m1, mr1 * mr1 / j1)  # J1 >= m1 lc1²
    return PendubotParameters(m1=m1, m2=m2, l1=l1, l2=template.l2, lc1=mr1 / m1, lc2=t3 / m2,
                              I1=max(j1 - mr1 * mr1 / m1, 0.0), I2=max(t2 - t3 * t3 / m2, 0.0), b1=max(b1, 0.0),
                              b2=max(b2, 0.0), torque_limit=template.torque_limit, gravity=template.gravity)


def refit_parameters(q: np.ndarray, qd: np.ndarray, qdd: np.ndarray, torque: np.ndarray,
                     template: PendubotParameters, ridge: float = 1e-6, *,
                     actuated_joint: int = 0) -> PendubotParameters | None:
    """Least-squares θ from samples of the true robot, as a physical Pendubot (None when not identifiable).

    Minimises ``‖Y θ − b‖² + λ ‖θ − θ_template‖²`` (b = (τ, 0) for the Pendubot, (0, τ) for the acrobot) with
    ``λ = ridge · ‖Y‖_F² / 6`` (a small pull towards the previous model where the data do not excite a parameter).

    Parameters
    ----------
    q, qd, qdd : numpy.ndarray
        (N, 2) smoothed positions, velocities, accelerations of the trials [rad, rad/s, rad/s²].
    torque : numpy.ndarray
        (N,) torque of the actuated joint applied at those samples [N·m].
    template : PendubotParameters
        The previous model (prior and kinematics).
    ridge : float
        Relative weight λ of the pull, >= 0.
    actuated_joint : int
        The joint ``torque`` acts on: 0 = the shoulder (the Pendubot), 1 = the elbow (the acrobot).

    Returns
    -------
    PendubotParameters or None
        None with fewer than 50 samples or if the fitted θ is not that of any physical Pendubot.
    """
    if isinstance(actuated_joint, bool) or actuated_joint not in (0, 1):
        raise ValueError(f"refit_parameters.actuated_joint: expected 0 (shoulder, the Pendubot) or 1 (elbow, the "
                         f"acrobot), received {actuated_joint!r}")
    if q.shape[0] < 50:
        return None
    Y = pendubot_regressor(q, qd, qdd, template.l1, template.gravity)
    rows = [np.asarray(torque, dtype=float).ravel(), np.zeros(q.shape[0])]
    b = np.concatenate(rows if actuated_joint == 0 else rows[::-1])
    prior = base_parameters(template)
    lam = ridge * float(np.sum(Y * Y)) / Y.shape[1]
    A = Y.T @ Y + lam * np.eye(Y.shape[1])
    theta = np.linalg.solve(A, Y.T @ b + lam * prior)
    return parameters_from_base(theta, template)
