"""Tests of fl_drake.learning.basis_gp: the Pendubot passive basis holds every rigid-body ε_u, the GP with explicit
basis functions against an independent two-stage computation, its gradients, state, files and bad inputs."""

from __future__ import annotations

import numpy as np
import pytest

from fl_drake.experiments.pendubot_learning import nominal_parameters
from fl_drake.learning import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.learning.basis_gp import BasisGaussianProcess, basis_features, basis_weights
from fl_drake.models import PendubotParameters
from fl_drake.planning.residual_dynamics import PendubotDynamics

_SCALE = np.array([1.0, 1.0, 5.0, 5.0, 20.0])


def _inputs(n, seed=0):
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-np.pi, np.pi, (n, 2)), rng.uniform(-8, 8, (n, 2)),
                            rng.uniform(-40, 40, n)])


def _passive_error(true, nominal, X):
    """ε_u = q̈_u(true) − q̈_u(nominal) at the same (q, q̇, q̈_a): the closed-form passive rows of both models."""
    s = X[:, :4].T
    return (PendubotDynamics(true).passive_acceleration_prediction(s, X[:, 4])
            - PendubotDynamics(nominal).passive_acceleration_prediction(s, X[:, 4]))[:, None]


def _gp(beta, noise=1e-4):
    return BasisGaussianProcess(5, 1, SquaredExponentialKernel((1.0,) * 5, 1.0), GPConfig(capacity=300,
                                noise_variance=noise), input_scale=_SCALE, basis="pendubot_passive", weights=beta)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_pendubot_passive_basis_holds_any_rigid_body_error_exactly(seed):
    true = PendubotParameters()
    nominal = nominal_parameters(true, 0.3, seed)
    X = _inputs(400, seed)
    Y = _passive_error(true, nominal, X)
    beta = basis_weights("pendubot_passive", X[:50], Y[:50])
    H = basis_features("pendubot_passive", X)[0]
    assert np.max(np.abs(H @ beta - Y)) < 1e-6 * np.max(np.abs(Y))  # off the 50 fitted points too
    # the weights are the differences of the passive row's ratios (a/j2 = 1, h/j2, g2/j2, b2/j2), independently
    def ratios(p):
        j2 = p.I2 + p.m2 * p.lc2**2
        return np.array([1.0, p.m2 * p.l1 * p.lc2 / j2, p.m2 * p.lc2 * p.gravity / j2, p.b2 / j2])
    np.testing.assert_allclose(beta[:, 0], ratios(nominal) - ratios(true), rtol=1e-6, atol=1e-7)


def test_predictions_are_the_basis_plus_a_plain_gp_of_the_remainder():
    X = _inputs(120, 3)
    Y = np.sin(X[:, :1]) + 0.3 * X[:, 4:5] + 0.05 * X[:, 2:3] ** 2
    beta = basis_weights("pendubot_passive", X, Y)
    gp = _gp(beta)
    gp.add_batch(X[:80], Y[:80])
    plain = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((1.0,) * 5, 1.0),
                                  GPConfig(capacity=300, noise_variance=1e-4), input_scale=_SCALE)
    H = basis_features("pendubot_passive", X)[0]
    plain.add_batch(X[:80], Y[:80] - H[:80] @ beta)
    np.testing.assert_allclose(gp.predict(X[80:]), plain.predict(X[80:]) + H[80:] @ beta, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(gp.predict(X[90]), gp.predict(X[90], validate=False), rtol=1e-12)
    np.testing.assert_allclose(gp.basis_mean(X[80:]), H[80:] @ beta)
    mean, std = gp.predict(X[80:], return_std=True)
    np.testing.assert_allclose(std, plain.predict(X[80:], return_std=True)[1])  # the variance is the GP part's
    gp.add(X[85], Y[85])
    plain.add(X[85], Y[85] - H[85] @ beta)
    np.testing.assert_allclose(gp.predict(X[100]), plain.predict(X[100]) + H[100] @ beta, rtol=1e-10)


def test_mean_gradient_matches_central_differences():
    X = _inputs(60, 4)
    Y = np.cos(X[:, 1:2]) * X[:, 4:5] + X[:, 3:4]
    gp = _gp(basis_weights("pendubot_passive", X, Y))
    gp.add_batch(X, Y)
    Xq = _inputs(5, 5)
    mean, grad = gp.predict_with_gradient(Xq)
    h = 1e-6
    numeric = np.stack([(gp.predict(Xq + h * e) - gp.predict(Xq - h * e)) / (2 * h) for e in np.eye(5)], axis=-1)
    np.testing.assert_allclose(grad, numeric, rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(gp.mean_gradient(Xq[0]), numeric[0], rtol=1e-5, atol=1e-6)
    np.testing.assert_allclose(mean, gp.predict(Xq))


def test_empty_gp_predicts_the_basis_alone():
    beta = np.array([[0.5], [-1.0], [2.0], [0.1]])
    gp = _gp(beta)
    X = _inputs(4, 6)
    np.testing.assert_allclose(gp.predict(X), basis_features("pendubot_passive", X)[0] @ beta)


def test_state_and_file_round_trip_restore_the_subclass(tmp_path):
    X = _inputs(50, 7)
    Y = X[:, 2:3] * 0.2 + np.sin(X[:, :1] + X[:, 1:2])
    gp = _gp(basis_weights("pendubot_passive", X, Y))
    gp.fit_hyperparameters(X, Y, seed=0)
    again = BasisGaussianProcess.from_state(gp.to_state())
    np.testing.assert_array_equal(again.predict(X), gp.predict(X))
    gp.save(tmp_path / "eps_u.npz")
    loaded = OnlineGaussianProcess.load(tmp_path / "eps_u.npz")
    assert isinstance(loaded, BasisGaussianProcess) and loaded.basis == "pendubot_passive"
    np.testing.assert_array_equal(loaded.predict(X), gp.predict(X))
    np.testing.assert_array_equal(loaded.weights, gp.weights)


def test_bad_inputs_name_the_parameter():
    with pytest.raises(ValueError, match=r"BasisGaussianProcess\.basis: expected one of .*received 'acrobot'"):
        BasisGaussianProcess(5, 1, SquaredExponentialKernel((1.0,) * 5, 1.0), basis="acrobot",
                             weights=np.zeros((4, 1)))
    with pytest.raises(ValueError, match=r"BasisGaussianProcess\.basis: expected a basis of input dimension 3"):
        BasisGaussianProcess(3, 1, SquaredExponentialKernel((1.0,) * 3, 1.0), basis="pendubot_passive",
                             weights=np.zeros((4, 1)))
    with pytest.raises(ValueError, match=r"weights"):
        _gp(np.zeros((3, 1)))
    with pytest.raises(ValueError, match=r"basis_weights\.ridge: expected a finite number >= 0, received -1"):
        basis_weights("pendubot_passive", _inputs(10), np.zeros((10, 1)), ridge=-1.0)
    with pytest.raises(ValueError, match=r"basis_weights\.X"):
        basis_weights("pendubot_passive", np.zeros((10, 4)), np.zeros((10, 1)))
    with pytest.raises(ValueError, match=r"BasisGaussianProcess\.from_state\.state: expected a state with"):
        BasisGaussianProcess.from_state(OnlineGaussianProcess(5, 1, SquaredExponentialKernel((1.0,) * 5, 1.0))
                                        .to_state())
