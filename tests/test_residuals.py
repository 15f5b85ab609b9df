"""The residual formulas against the physics they encode (independent closed forms, not the functions themselves)."""

from __future__ import annotations

import numpy as np
import pytest

from fl_drake.residual.formulas import (
    actuated_residual,
    collocated_terms,
    passive_prediction,
    passive_residual,
    torque_residual,
)


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    a = rng.standard_normal((n, n))
    return a @ a.T + n * np.eye(n)


def test_torque_residual_is_the_torque_the_nominal_model_misses():
    # Paper eq. (10): under tau = M_hat u + n_hat + eps the true plant M qdd + n = tau gives
    # M_hat (u - qdd) + eps = (M - M_hat) qdd + (n - n_hat).
    rng = np.random.default_rng(0)
    for _ in range(20):
        n = 7
        m_true, m_hat = _spd(rng, n), _spd(rng, n)
        n_true, n_hat, u, eps = (rng.standard_normal(n) for _ in range(4))
        tau = m_hat @ u + n_hat + eps
        qdd = np.linalg.solve(m_true, tau - n_true)
        np.testing.assert_allclose(torque_residual(m_hat, u, qdd, eps), (m_true - m_hat) @ qdd + n_true - n_hat,
                                   atol=1e-10)


def test_torque_residual_batch_and_buffer_forms_agree_with_the_single_form():
    rng = np.random.default_rng(1)
    m = np.stack([_spd(rng, 3) for _ in range(5)])
    u, qdd, eps = (rng.standard_normal((5, 3)) for _ in range(3))
    batch = torque_residual(m, u, qdd, eps)
    out = np.empty(3)
    for k in range(5):
        expected = m[k] @ (u[k] - qdd[k]) + eps[k]
        np.testing.assert_allclose(batch[k], expected, atol=1e-12)
        np.testing.assert_allclose(torque_residual(m[k], u[k], qdd[k], eps[k], out=out), expected, atol=1e-12)
        for alias in ("u", "qdd"):  # the buffer may be u or q̈ (written in place)
            values = {"u": u[k].copy(), "qdd": qdd[k].copy(), "eps": eps[k].copy()}
            result = torque_residual(m[k], values["u"], values["qdd"], values["eps"], out=values[alias])
            assert result is values[alias]
            np.testing.assert_allclose(result, expected, atol=1e-12)


def _pendubot(q2: float, v: np.ndarray, p: dict) -> tuple[np.ndarray, np.ndarray]:
    """Textbook Pendubot M(q) and C(q, v)v + g(q) (q1 = 0 for gravity simplicity is not assumed)."""
    j1, j2 = p["I1"] + p["m1"] * p["lc1"] ** 2, p["I2"] + p["m2"] * p["lc2"] ** 2
    h = p["m2"] * p["l1"] * p["lc2"]
    c2, s2 = np.cos(q2), np.sin(q2)
    m = np.array([[j1 + j2 + p["m2"] * p["l1"] ** 2 + 2 * h * c2, j2 + h * c2], [j2 + h * c2, j2]])
    bias = np.array([-h * s2 * (2 * v[0] * v[1] + v[1] ** 2), h * s2 * v[0] ** 2])
    return m, bias


def test_collocated_terms_and_passive_prediction_make_the_passive_row_hold():
    p = {"m1": 0.5, "m2": 0.7, "l1": 0.5, "lc1": 0.25, "lc2": 0.3, "I1": 0.01, "I2": 0.02}
    rng = np.random.default_rng(2)
    a, u = np.array([0]), np.array([1])
    for _ in range(20):
        q2, v, qdd_a = rng.uniform(-3, 3), rng.standard_normal(2), rng.standard_normal(1)
        m, bias = _pendubot(q2, v, p)
        qdd_u = passive_prediction(m, bias, qdd_a, a, u)
        # passive row: M_ua qdd_a + M_uu qdd_u + n_u = 0
        assert m[1, 0] * qdd_a[0] + m[1, 1] * qdd_u[0] + bias[1] == pytest.approx(0.0, abs=1e-12)
        m_bar, n_bar = collocated_terms(m, bias, a, u)
        # the actuated row with that qdd_u is the torque the collocated form gives: tau = M_bar qdd_a + n_bar
        tau = m[0, 0] * qdd_a[0] + m[0, 1] * qdd_u[0] + bias[0]
        assert m_bar @ qdd_a + n_bar == pytest.approx([tau], abs=1e-12)


def test_collocated_terms_of_several_passive_joints_are_the_schur_complement():
    # a random SPD 4 × 4 mass matrix, actuated (0, 2), passive (1, 3): against the inverse written out
    rng = np.random.default_rng(5)
    root = rng.standard_normal((4, 4))
    m, bias = root @ root.T + 4.0 * np.eye(4), rng.standard_normal(4)
    a, u = np.array([0, 2]), np.array([1, 3])
    m_bar, n_bar = collocated_terms(m, bias, a, u)
    inverse_uu = np.linalg.inv(m[np.ix_(u, u)])
    np.testing.assert_allclose(m_bar, m[np.ix_(a, a)] - m[np.ix_(a, u)] @ inverse_uu @ m[np.ix_(u, a)], rtol=1e-12)
    np.testing.assert_allclose(n_bar, bias[a] - m[np.ix_(a, u)] @ inverse_uu @ bias[u], rtol=1e-12)
    # one passive joint among three (the division path) with two actuated
    m3, b3 = m[:3, :3], bias[:3]
    a, u = np.array([0, 2]), np.array([1])
    m_bar, n_bar = collocated_terms(m3, b3, a, u)
    np.testing.assert_allclose(m_bar, m3[np.ix_(a, a)] - np.outer(m3[a, 1], m3[1, a]) / m3[1, 1], rtol=1e-12)
    np.testing.assert_allclose(n_bar, b3[a] - m3[a, 1] * b3[1] / m3[1, 1], rtol=1e-12)


def test_collocated_terms_of_one_passive_joint_round_as_the_solve():
    # the division path gives the 1 × 1 solve's result bit for bit (the learning loop's runs stay reproducible)
    rng = np.random.default_rng(6)
    for _ in range(500):
        root = rng.uniform(0.01, 1.0, (2, 2))
        m, bias = root @ root.T, rng.standard_normal(2)
        for a, u in ((np.array([0]), np.array([1])), (np.array([1]), np.array([0]))):
            m_bar, n_bar = collocated_terms(m, bias, a, u)
            assert m_bar[0, 0] == (m[np.ix_(a, a)] - m[np.ix_(a, u)] @ np.linalg.solve(m[np.ix_(u, u)],
                                                                                      m[np.ix_(u, a)]))[0, 0]
            assert n_bar[0] == (bias[a] - m[np.ix_(a, u)] @ np.linalg.solve(m[np.ix_(u, u)], bias[u]))[0]


def test_actuated_residual_is_zero_for_the_exact_model_and_the_missing_torque_otherwise():
    m_bar, n_bar = np.array([[0.3]]), np.array([0.4])
    qdd = np.array([2.0])
    assert actuated_residual(m_bar @ qdd + n_bar, m_bar, qdd, n_bar) == pytest.approx([0.0])
    assert actuated_residual(m_bar @ qdd + n_bar + 0.25, m_bar, qdd, n_bar) == pytest.approx([0.25])
    # N samples of one actuator: M_bar (N,), qdd (N, 1)
    tau, mb, q, nb = np.array([[1.0], [2.0]]), np.array([0.5, 0.25]), np.array([[2.0], [4.0]]), np.array([[0.0], [1.0]])
    np.testing.assert_allclose(actuated_residual(tau, mb, q, nb), [[0.0], [0.0]])
    np.testing.assert_allclose(passive_residual([1.0, 2.0], [0.5, 2.5]), [0.5, -0.5])
