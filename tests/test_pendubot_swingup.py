"""The learning swing-up loop (seed 0), its baseline, the ε_u samples and bad inputs."""

from __future__ import annotations

import numpy as np
import pytest

from fl_drake.experiments.pendubot_swingup import (
    PendubotSwingUpConfig,
    ResidualGPOptions,
    actuated_residual_samples,
    passive_residual_samples,
    run_pendubot_swingup,
)
from fl_drake.models import PendubotParameters
from fl_drake.planning.residual_dynamics import PendubotDynamics


@pytest.fixture(scope="module")
def learned():
    # seed 0 (the paper's scenario): fails at iteration 1 and learns the swing-up in 3 (benchmarks/bench_swingup.py)
    return run_pendubot_swingup(PendubotSwingUpConfig(seed=0, max_iterations=5))


def test_loop_learns_the_swing_up_within_max_iterations(learned):
    assert learned.success
    assert learned.iterations_to_success is not None and learned.iterations_to_success <= 5
    last = learned.iterations[-1]
    assert last.success and last.reached_goal and last.balanced
    assert np.all(np.abs(last.final_state_error[:2]) <= 0.05)
    assert last.min_tip_height >= 0.9
    # the first trial on the 30 % wrong model does not make it, and learning reduces the tracking error
    if learned.iterations_to_success > 1:
        assert learned.iterations[0].tracking_rms.max() > 2 * last.tracking_rms.max()
    summary = learned.summary()
    assert summary["iterations_to_success"] == learned.iterations_to_success


def test_baseline_without_learning_fails_on_seed0():
    # seed 0: the same controller on the nominal model (no ε_a, no ε_u) fails where the learning loop succeeds
    baseline = run_pendubot_swingup(PendubotSwingUpConfig(seed=0, learn=False))
    assert len(baseline.iterations) == 1
    assert not baseline.success


def test_passive_samples_vanish_on_a_trajectory_of_the_nominal_model():
    params = PendubotParameters()
    dyn = PendubotDynamics(params)
    period = 1e-3
    x = np.array([0.2, -0.1, 0.0, 0.0])
    q = []
    for k in range(400):
        q.append(x[:2].copy())
        tau = 0.5 * np.sin(5 * k * period)
        for _ in range(10):  # 10 RK-free sub-steps of the exact model
            x = x + (period / 10) * dyn.state_derivative(x, tau)
    X, Y = passive_residual_samples(dyn, np.array(q), period, 31, 3)
    assert X.shape == (400, 5) and Y.shape == (400, 1)
    assert np.abs(Y[20:-20]).max() < 0.05 * np.abs(X[20:-20, 4]).max()


def test_actuated_samples_measure_the_torque_the_nominal_model_misses():
    true, nominal = PendubotParameters(), PendubotParameters(m2=0.65, I2=0.9 * PendubotParameters().I2)
    dyn = PendubotDynamics(true)
    period = 1e-3
    x = np.array([0.2, -0.1, 0.0, 0.0])
    q, torque = [], []
    for k in range(400):
        q.append(x[:2].copy())
        tau = 0.5 * np.sin(5 * k * period)
        torque.append(tau)
        for _ in range(10):
            x = x + (period / 10) * dyn.state_derivative(x, tau)
    q, torque = np.array(q), np.array(torque)
    X, Y = actuated_residual_samples(dyn, q, torque, period, 31, 3)
    assert X.shape == (400, 5) and Y.shape == (400, 1)
    assert np.abs(Y[20:-20]).max() < 0.02 * np.abs(torque).max()  # exact model: nothing missing
    # a wrong model misses exactly M̄ q̈_a + n̄ (true) − M̄ q̈_a − n̄ (nominal), evaluated independently
    _, Y_wrong = actuated_residual_samples(PendubotDynamics(nominal), q, torque, period, 31, 3)
    xs = np.vstack([X[:, :2].T, X[:, 2:4].T])
    m_t, n_t = PendubotDynamics(true).reduced_actuated_terms(xs)
    m_n, n_n = PendubotDynamics(nominal).reduced_actuated_terms(xs)
    expected = (m_t - m_n) * X[:, 4] + n_t - n_n
    assert np.allclose(Y_wrong[20:-20, 0], expected[20:-20] + Y[20:-20, 0], atol=1e-9)
    assert np.abs(expected).max() > 0.05
    with pytest.raises(ValueError, match="torque"):
        actuated_residual_samples(dyn, q, torque[:-1], period, 31, 3)


@pytest.mark.parametrize("mismatch", [-0.1, 1.0, 1.5])
def test_mismatch_outside_unit_interval_is_rejected(mismatch):
    with pytest.raises(ValueError, match="mismatch"):
        PendubotSwingUpConfig(mismatch=mismatch)


def test_other_bad_options_are_rejected():
    with pytest.raises(ValueError, match="perturbation"):
        PendubotSwingUpConfig(perturbation="gaussian")
    with pytest.raises(ValueError, match="max_iterations"):
        PendubotSwingUpConfig(max_iterations=0)
    with pytest.raises(ValueError, match="smoothing_window"):
        ResidualGPOptions(smoothing_window=4)
