"""The planner's analytic Jacobians against AutoDiff and central differences, with and without GP residuals, for the
Pendubot and the acrobot layout."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from _helpers import random_pendubot_gp

from fl_drake.learning.gaussian_process import OnlineGaussianProcess
from fl_drake.models import PendubotParameters
from fl_drake.planning import SwingUpConfig, check_planner_gradients
from fl_drake.planning import transcription as transcription_module
from fl_drake.planning.pendubot_derivatives import gp_mean_and_jacobian, pfl_torque_and_jacobians
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.planning.transcription import HermiteSimpsonTranscription


def _random_gp(seed: int, output_scale: float) -> OnlineGaussianProcess:
    return random_pendubot_gp(seed, output_scale, 80)


CASES = {
    "default": PendubotDynamics(PendubotParameters()),
    "default+gp": PendubotDynamics(PendubotParameters(), _random_gp(0, 2.0), _random_gp(1, 0.5)),
    "dfki_c0+gp": PendubotDynamics(PendubotParameters.dfki_c0(), _random_gp(2, 3.0), _random_gp(3, 1.0)),
    # the acrobot: the same robot with the elbow actuated (its passive-row inertia M11(q2) has its own partials)
    "acrobot_dfki_c0": PendubotDynamics(PendubotParameters.dfki_c0(), actuated_joint=1),
    "acrobot_default+gp": PendubotDynamics(PendubotParameters(b1=0.02, b2=0.03), _random_gp(4, 2.0), _random_gp(5, 0.5),
                                           actuated_joint=1),
}


@pytest.mark.parametrize("name", list(CASES))
def test_analytic_jacobians_match_autodiff_and_central_differences(name):
    config = SwingUpConfig(num_knots=6, torque_samples_per_interval=2, max_duration=8.0)
    check = check_planner_gradients(CASES[name], config, num_points=3, seed=1)
    assert set(check.errors) >= {"pfl_dynamics", "torque_dynamics", "pfl_torque", "constraint[acceleration]",
                                 "constraint[torque]", "cost[acceleration, leaderboard]", "cost[torque, energy]"}
    assert check.passed(1e-6), check.errors


def test_the_trust_region_term_has_its_analytic_gradient():
    dynamics = CASES["default+gp"]
    gp = dynamics.residual
    rng = np.random.default_rng(7)
    Q = np.vstack([gp.X[:2] + 0.05, rng.uniform(-1.0, 1.0, size=(3, 5)) * np.array([np.pi, np.pi, 6.0, 6.0, 20.0])])
    ratio, grad = gp.variance_ratio_with_gradient(Q)
    _, std = gp.predict(Q, return_std=True)
    prior = np.sqrt(gp.kernel.signal_variance) * gp.output_scale[0]
    assert np.allclose(ratio, (std[:, 0] / prior) ** 2) and np.all((ratio >= 0.0) & (ratio <= 1.0))
    h = 1e-6
    fd = np.stack([(gp.variance_ratio_with_gradient(Q + h * e)[0] - gp.variance_ratio_with_gradient(Q - h * e)[0])
                   / (2 * h) for e in np.eye(5)], axis=1)
    assert np.allclose(grad, fd, atol=1e-7) and np.abs(grad).max() > 1e-3
    config = SwingUpConfig(num_knots=6, torque_samples_per_interval=2, max_duration=8.0, input_kind="acceleration",
                           residual_variance_weight=30.0)
    check = check_planner_gradients(dynamics, config, num_points=2, seed=3)
    assert check.passed(1e-6), check.errors
    # the term is in the cost: weight·price·∫ r dt on the knots (trapezoid)
    with_term = HermiteSimpsonTranscription(dynamics, replace(config, cost="effort"), 3.0)
    without = HermiteSimpsonTranscription(dynamics, replace(config, cost="effort", residual_variance_weight=0.0), 3.0)
    X, U = rng.normal(size=(6, 4)), 5.0 * rng.normal(size=6)
    z = with_term.join(0.1, X, U)
    r = gp.variance_ratio_with_gradient(np.column_stack([X, U]))[0]
    expected = 30.0 * 0.1 * (r.sum() - 0.5 * (r[0] + r[-1]))
    assert with_term.cost_value_and_gradient(z)[0] - without.cost_value_and_gradient(z)[0] == pytest.approx(expected)


def test_gp_terms_are_in_the_jacobians():
    dynamics = CASES["default+gp"]
    rng = np.random.default_rng(5)
    X, U = rng.normal(size=(4, 4)), rng.normal(size=4)
    _, with_gp, _ = pfl_torque_and_jacobians(dynamics, X, U)
    _, without, _ = pfl_torque_and_jacobians(PendubotDynamics(dynamics.params), X, U)
    _, gp_jac = gp_mean_and_jacobian(dynamics.actuated_residual, np.column_stack([X, U]))
    assert np.allclose(with_gp - without, gp_jac[:, :4], atol=1e-12)
    assert np.abs(gp_jac).max() > 1e-2
    h = 1e-6  # the GP Jacobian itself, against central differences of the GP's mean
    gp = dynamics.actuated_residual
    Z = np.column_stack([X, U])
    fd = np.stack([(gp.predict(Z + h * e)[:, 0] - gp.predict(Z - h * e)[:, 0]) / (2 * h) for e in np.eye(5)], axis=1)
    assert np.allclose(gp_jac, fd, atol=1e-7)


def test_the_check_detects_a_wrong_jacobian(monkeypatch):
    def wrong(dynamics, X, U):
        tau, d_x, d_u = pfl_torque_and_jacobians(dynamics, X, U)
        return tau, d_x, 1.1 * d_u

    monkeypatch.setattr(transcription_module, "pfl_torque_and_jacobians", wrong)
    check = check_planner_gradients(CASES["default"], SwingUpConfig(num_knots=5), num_points=1)
    assert not check.passed(1e-6)
    assert check.errors["constraint[acceleration]"] > 1e-3
    assert check.errors["constraint[torque]"] < 1e-6


def test_bad_arguments_are_rejected():
    with pytest.raises(ValueError, match="dynamics"):
        check_planner_gradients("model")
    with pytest.raises(ValueError, match="num_points"):
        check_planner_gradients(CASES["default"], num_points=0)
    with pytest.raises(ValueError, match="config"):
        check_planner_gradients(CASES["default"], config={"num_knots": 5})
