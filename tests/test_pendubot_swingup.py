"""The Pendubot swing-up: its config (validation, rule, aliases), the offline residual samples, the learning loop."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest

from fl_drake.choices import Distribution
from fl_drake.config import EstimatorConfig, SensingConfig
from fl_drake.controller.partial_feedback_linearization import ReducedActuatedModel
from fl_drake.diagrams.swingup import nominal_pendubot_plant
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig, TrialDataConfig
from fl_drake.experiments.pendubot_learning import IterationProgress, run_pendubot_swingup
from fl_drake.experiments.pendubot_legacy import ResidualGPOptions
from fl_drake.experiments.pendubot_samples import (
    actuated_residual_samples,
    passive_residual_samples,
    smoothed_samples,
)
from fl_drake.models import PendubotParameters
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.reporting.pendubot import swingup_iterations_table

TC = 1e-3


@pytest.fixture(scope="module")
def learned():
    # seed 0 (the paper's scenario): the first trial on the 30 % wrong model does not reach the goal
    reports = []
    result = run_pendubot_swingup(PendubotSwingUpConfig(seed=0, max_iterations=5), progress=reports.append)
    return result, reports


def test_loop_learns_the_swing_up_within_max_iterations(learned):
    result, reports = learned
    assert result.success and result.iterations_to_success <= 5
    last = result.iterations[-1]
    assert last.success and last.reached_goal and last.balanced and last.benchmark_success
    assert np.all(np.abs(last.final_state_error[:2]) <= 0.05)
    assert last.min_tip_height >= 0.9 * (result.true_parameters.l1 + result.true_parameters.l2)
    # every trial covers the benchmark's 10-s window and is scored on the executed true trajectory
    for it in result.iterations:
        assert it.times[-1] >= 10.0 - 1e-9 or not it.balanced
        assert it.leaderboard.version == "v2"
    assert last.leaderboard.success and last.leaderboard.n_samples == 5000 and 0.0 < last.leaderboard.score < 1.0
    # learning reduces the tracking error of the first, failed trial
    if result.iterations_to_success > 1:
        assert result.iterations[0].tracking_rms.max() > 2 * last.tracking_rms.max()


def test_progress_is_reported_once_per_iteration_and_the_result_carries_the_resolved_config(learned):
    result, reports = learned
    assert [p.iteration for p in reports] == [it.iteration for it in result.iterations]
    assert all(isinstance(p, IterationProgress) and "iteration" in p.line() for p in reports)
    assert reports[-1].success and reports[-1].score == pytest.approx(result.iterations[-1].leaderboard.score)
    assert result.config.estimator is not None and result.config.actuated.gp is not None
    assert result.policy is not None and result.policy.plan is result.iterations[-1].plan
    summary = result.summary()
    assert summary["iterations_to_success"] == result.iterations_to_success
    assert summary["score_v2"] == pytest.approx(result.iterations[-1].leaderboard.score)
    table = swingup_iterations_table(summary)
    assert table.count("\n") == len(result.iterations) + 1 and "v2 score" in table


def test_baseline_without_learning_fails_on_seed0():
    # seed 0: the same controller on the nominal model (no ε_a, no ε_u) fails where the learning loop succeeds
    baseline = run_pendubot_swingup(PendubotSwingUpConfig(seed=0, learn=False))
    assert len(baseline.iterations) == 1
    assert not baseline.success


def _simulate(params: PendubotParameters, steps: int = 400) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Positions, states, torques and accelerations of a semi-implicit Euler trajectory (Drake's discrete plant).

    v_{k+1} = v_k + Tc a(x_k, τ_k), q_{k+1} = q_k + Tc v_{k+1}: the second difference of q at k is a(x_k, τ_k).
    """
    dyn = PendubotDynamics(params)
    x = np.array([0.2, -0.1, 0.0, 0.0])
    q, states, torque, acceleration = [], [], [], []
    for k in range(steps):
        tau = 0.5 * np.sin(5 * k * TC)
        xdot = dyn.state_derivative(x, tau)
        q.append(x[:2].copy())
        states.append(x.copy())
        torque.append(tau)
        acceleration.append(xdot[2])
        v = x[2:] + TC * xdot[2:]
        x = np.r_[x[:2] + TC * v, v]
    return np.array(q), np.array(states), np.array(torque), np.array(acceleration)


def test_passive_samples_vanish_on_a_trajectory_of_the_nominal_model():
    params = PendubotParameters()
    q, _, _, _ = _simulate(params)
    X, Y = passive_residual_samples(PendubotDynamics(params), q, TC, 31, 3)
    assert X.shape == (400, 5) and Y.shape == (400, 1)
    assert np.abs(Y[20:-20]).max() < 0.05 * np.abs(X[20:-20, 4]).max()


def test_actuated_samples_measure_the_torque_the_nominal_model_misses():
    true = PendubotParameters()
    nominal = PendubotParameters(m2=0.65, I2=0.9 * true.I2)
    q, states, torque, acceleration = _simulate(true)
    X, Y = actuated_residual_samples(PendubotDynamics(nominal), q, torque, TC, 31, 3)
    assert X.shape == (400, 5) and Y.shape == (400, 1)
    # independent formula: τ − M̄ q̈_a − n̄ with the exact accelerations of the simulation and Drake's nominal plant
    model = ReducedActuatedModel(*nominal_pendubot_plant(nominal))
    expected = np.array([tau - model.terms(x)[0][0, 0] * a - model.terms(x)[1][0]
                         for x, tau, a in zip(states, torque, acceleration, strict=True)])
    assert np.abs(expected).max() > 0.05  # the wrong model does miss something
    # up to the smoothing bias of SG(31, 3) (0.15 % on q̈ here), below the torque change of one step (2.5e-3 N·m)
    assert np.abs(Y[20:-20, 0] - expected[20:-20]).max() < 1e-3
    shifted = expected[20:-20] + torque[19:-21] - torque[20:-20]  # paired with the previous step's torque
    assert np.abs(Y[20:-20, 0] - shifted).max() > 1e-3
    _, Y_true = actuated_residual_samples(PendubotDynamics(true), q, torque, TC, 31, 3)
    assert np.abs(Y_true[20:-20]).max() < 2e-3 * np.abs(torque).max()  # exact model: nothing missing
    with pytest.raises(ValueError, match="torque"):
        actuated_residual_samples(PendubotDynamics(true), q, torque[:-1], TC, 31, 3)


def test_backward_sample_velocity_is_the_discrete_plants_state_velocity():
    q, states, torque, acceleration = _simulate(PendubotParameters())
    central = smoothed_samples(q, torque, TC, 5, 3)
    backward = smoothed_samples(q, torque, TC, 5, 3, sample_velocity="backward")
    inner = slice(10, -10)
    # v_k of v_{k+1} = v_k + Tc a_k, up to SG(5, 3)'s error on the stepwise acceleration; the central estimate is
    # (v_k + v_{k+1}) / 2, off by Tc a_k / 2
    off = np.abs(central.qd[inner, 0] - states[inner, 2]).max()
    assert off == pytest.approx(0.5 * TC * np.abs(acceleration[inner]).max(), rel=0.05)
    assert np.abs(backward.qd[inner] - states[inner, 2:]).max() < 0.02 * off
    assert np.abs(backward.qdd[inner, 0] - acceleration[inner]).max() < 1e-3 * np.abs(acceleration).max()


def test_offline_smoothing_window_follows_the_sensor():
    windows = [PendubotSwingUpConfig(encoder_bits=b).resolved().trial_data.smoothing_window for b in (None, 20, 16, 12)]
    assert windows[0] == 5 and windows == sorted(windows) and windows[-1] > windows[1]
    data = TrialDataConfig()
    sensing = SensingConfig(encoder_bits=16)
    w = data.recommended_window(sensing, TC, 50.0)
    noise = lambda window: sensing.acceleration_noise_std(EstimatorConfig(smoothing_window=window, polyorder=3),  # noqa: E731
                                                          TC)
    assert noise(w) <= 0.02 * 50.0 < noise(w - 2)  # the shortest window within 2 % of the acceleration scale


def test_config_composes_the_shared_configs_and_resolves_the_sensor_rule():
    config = PendubotSwingUpConfig(encoder_bits=16)
    assert config.sensing == SensingConfig(encoder_bits=16) and config.encoder_bits == 16
    assert config.estimator is None and config.actuated.gp is None
    resolved = config.resolved()
    a_s = config.actuated.input_scale[4]
    assert resolved.estimator == SensingConfig(encoder_bits=16).recommended_estimator(TC, a_s)
    assert resolved.estimator.smoothing_window is not None  # a 16-bit sensor gets a smoothing window
    assert resolved.actuated.gp.noise_variance == pytest.approx(
        SensingConfig(encoder_bits=16).recommended_noise_variance(resolved.estimator, TC, a_s))
    assert resolved.resolved() == resolved and resolved.true_parameters == PendubotParameters()
    ideal = PendubotSwingUpConfig().resolved()
    assert ideal.estimator == EstimatorConfig()
    explicit = PendubotSwingUpConfig(encoder_bits=16, estimator=EstimatorConfig()).resolved()
    assert explicit.estimator == EstimatorConfig()  # a stated estimator is kept
    assert pickle.loads(pickle.dumps(resolved)) == resolved


def test_old_names_are_deprecated_aliases():
    with pytest.warns(DeprecationWarning, match="perturbation"):
        config = PendubotSwingUpConfig(perturbation="uniform")
    assert config.distribution is Distribution.UNIFORM
    with pytest.warns(DeprecationWarning, match="estimator_window"):
        assert PendubotSwingUpConfig(estimator_window=21).estimator.smoothing_window == 21
    with pytest.warns(DeprecationWarning, match="ResidualGPOptions"):
        options = ResidualGPOptions(passive_points_per_trial=200, actuated_capacity=150)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        new = PendubotSwingUpConfig(**options.configs())
    assert new.trial_data.points_per_trial == 200 and new.actuated.gp.capacity == 150


@pytest.mark.parametrize(("field", "value"), [
    ("period_s", "1e-3"), ("mismatch", 1.0), ("mismatch", -0.1), ("seed", -1), ("max_iterations", 0),
    ("distribution", "gaussian"), ("learn", "yes"), ("true_parameters", {"m1": 1.0}), ("sensing", 16),
    ("balance_duration", 0.0), ("height_fraction", 1.5), ("planner", None), ("disturbances", "none"),
])
def test_bad_fields_are_value_errors_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"PendubotSwingUpConfig.{field}"):
        PendubotSwingUpConfig(**{field: value})


def test_bad_trial_data_is_rejected():
    with pytest.raises(ValueError, match="TrialDataConfig.smoothing_window"):
        TrialDataConfig(smoothing_window=4)
    with pytest.raises(ValueError, match="TrialDataConfig.smoothing_polyorder"):
        TrialDataConfig(smoothing_window=7, smoothing_polyorder=7)
    with pytest.raises(ValueError, match="config"):
        run_pendubot_swingup("fast")
