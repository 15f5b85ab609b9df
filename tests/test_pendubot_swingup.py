"""The Pendubot swing-up: its config (groups, validation, rule), the offline residual samples, the learning loop."""

from __future__ import annotations

import pickle
from dataclasses import fields, replace

import numpy as np
import pytest

from fl_drake.choices import PlannerCost, SampleVelocity
from fl_drake.config import EstimatorConfig, SensingConfig
from fl_drake.diagrams.swingup import nominal_pendubot_plant
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.experiments.pendubot_learning import (
    IterationProgress,
    initial_nominal_parameters,
    run_pendubot_swingup,
)
from fl_drake.experiments.pendubot_results import IterationResult, TrialRecord, evaluate_trial, failed_iteration
from fl_drake.experiments.pendubot_samples import (
    PASSIVE_BASIS,
    actuated_residual_samples,
    passive_residual_samples,
    smoothed_samples,
)
from fl_drake.experiments.pendubot_session import PendubotLearningSession
from fl_drake.experiments.pendubot_settings import SuccessCriteria, TrialSettings
from fl_drake.experiments.pendubot_stages import (
    GP_ONLY_TRUST_REGION_WEIGHT,
    OfflineLearningConfig,
    ReplanningConfig,
    TrialDataConfig,
    TrialLengthConfig,
)
from fl_drake.experiments.pendubot_trial import run_swingup_trial
from fl_drake.learning.basis_gp import BasisGaussianProcess
from fl_drake.models import PendubotParameters
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.reporting.pendubot import swingup_iterations_table
from fl_drake.residual.reduced_model import ReducedActuatedModel

TC = 1e-3
SG31 = EstimatorConfig(smoothing_window=31, polyorder=3)  # a long offline window (central sample velocity)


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
    criteria = result.config.criteria
    assert last.success and last.outcome.reached_goal and last.outcome.balanced and last.benchmark_success
    assert np.all(np.abs(last.outcome.final_state_error[:2]) <= criteria.position_tolerance)
    l1, l2 = result.true_parameters.l1, result.true_parameters.l2
    assert last.outcome.min_tip_height >= criteria.height_fraction * (l1 + l2)
    # every trial covers the benchmark's 10-s window and is scored on the executed true trajectory
    for it in result.iterations:
        assert it.times[-1] >= 10.0 - 1e-9 or not it.outcome.balanced
        assert it.leaderboard.version == "v2"
    assert last.leaderboard.success and last.leaderboard.n_samples == 5000 and 0.0 < last.leaderboard.score < 1.0
    # learning reduces the tracking error of the first, failed trial
    if result.iterations_to_success > 1:
        assert result.iterations[0].outcome.tracking_rms.max() > 2 * last.outcome.tracking_rms.max()


def test_progress_is_reported_once_per_iteration_and_the_result_carries_the_resolved_config(learned):
    result, reports = learned
    assert [p.iteration for p in reports] == [it.iteration for it in result.iterations]
    assert all(isinstance(p, IterationProgress) and "iteration" in p.line() for p in reports)
    assert reports[-1].success and reports[-1].score == pytest.approx(result.iterations[-1].leaderboard.score)
    assert result.config.estimator is not None and result.config.actuated.gp is not None
    assert result.policy is not None and result.policy.plan is result.iterations[-1].plan
    assert result.policy.settings == result.config.trial_settings  # the one object the loop and its policy share
    # the policy carries the ε_a dataset its successful trial ended with (a frozen replay predicts from it)
    assert result.policy.actuated_gp is not None and result.policy.actuated_gp.n_samples > 0
    summary = result.summary()
    assert summary["iterations_to_success"] == result.iterations_to_success
    assert summary["score_v2"] == pytest.approx(result.iterations[-1].leaderboard.score)
    table = swingup_iterations_table(summary)
    assert table.count("\n") == len(result.iterations) + 1 and "v2 score" in table


def _held_at(offset: float, duration: float) -> TrialRecord:
    """A record of the robot held near the goal, (π + offset, 0, 0, 0), every millisecond for ``duration``."""
    times = np.arange(int(round(duration / TC)) + 1) * TC
    states = np.tile([np.pi + offset, 0.0, 0.0, 0.0], (times.size, 1))
    zeros = np.zeros(times.size)
    return TrialRecord(times=times, states=states, measured=states[:, :2].copy(), torque=zeros, residual=zeros,
                       reference=np.tile([np.pi, 0.0, 0.0, 0.0], (times.size, 1)), saturated=zeros)


def test_one_meaning_of_success_and_benchmark_success():
    goal, robot = (np.pi, 0.0, 0.0, 0.0), PendubotParameters()
    outcome = evaluate_trial(_held_at(0.02, 10.0), 1.0, planned_end=10.0, goal=goal, true_parameters=robot)
    assert outcome.success and outcome.benchmark_success  # 0.02 rad: within both criteria
    tight = evaluate_trial(_held_at(0.02, 10.0), 1.0, planned_end=10.0, goal=goal, true_parameters=robot,
                           criteria=SuccessCriteria(position_tolerance=0.01))
    assert not tight.success and tight.benchmark_success  # the loop's tolerance is the criteria's, not a literal
    wide = evaluate_trial(_held_at(0.2, 10.0), 1.0, planned_end=10.0, goal=goal, true_parameters=robot)
    assert not wide.success and wide.benchmark_success  # 0.2 rad: the benchmark's 0.35, not the loop's 0.05
    with pytest.warns(UserWarning, match="5 s long, shorter than the benchmark's 10-s window"):
        short = evaluate_trial(_held_at(0.02, 5.0), 1.0, planned_end=5.0, goal=goal, true_parameters=robot)
    assert short.success and not short.benchmark_success and short.leaderboard.score == 0.0
    result = IterationResult(iteration=1, plan=None, planner_time=0.0, record=_held_at(0.02, 10.0), outcome=tight,
                             num_passive_points=0)
    assert (result.success, result.benchmark_success) == (tight.success, tight.benchmark_success)
    assert result.times is result.record.times and result.actual is result.record.states
    for proxy in ("reference", "residual", "tracking_rms", "final_state_error", "reached_goal", "min_tip_height"):
        assert not hasattr(result, proxy)  # in record / outcome
    failed = failed_iteration(2, "infeasible", 1.5, 10)
    assert not failed.success and not failed.benchmark_success and failed.summary()["planning_error"] == "infeasible"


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
    X, Y = passive_residual_samples(PendubotDynamics(params), q, TC, SG31)
    assert X.shape == (400, 5) and Y.shape == (400, 1)
    assert np.abs(Y[20:-20]).max() < 0.05 * np.abs(X[20:-20, 4]).max()


def test_actuated_samples_measure_the_torque_the_nominal_model_misses():
    true = PendubotParameters()
    nominal = PendubotParameters(m2=0.65, I2=0.9 * true.I2)
    q, states, torque, acceleration = _simulate(true)
    X, Y = actuated_residual_samples(PendubotDynamics(nominal), q, torque, TC, SG31)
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
    _, Y_true = actuated_residual_samples(PendubotDynamics(true), q, torque, TC, SG31)
    assert np.abs(Y_true[20:-20]).max() < 2e-3 * np.abs(torque).max()  # exact model: nothing missing
    with pytest.raises(ValueError, match="torque"):
        actuated_residual_samples(PendubotDynamics(true), q, torque[:-1], TC, SG31)
    with pytest.raises(ValueError, match="smoothed_samples.smoothing"):
        actuated_residual_samples(PendubotDynamics(true), q, torque, TC, EstimatorConfig())  # no window


def test_backward_sample_velocity_is_the_discrete_plants_state_velocity():
    q, states, torque, acceleration = _simulate(PendubotParameters())
    central = smoothed_samples(q, torque, TC, EstimatorConfig(smoothing_window=5, polyorder=3))
    backward = smoothed_samples(q, torque, TC, EstimatorConfig(smoothing_window=5, polyorder=3,
                                                               sample_velocity="backward"))
    inner = slice(10, -10)
    # v_k of v_{k+1} = v_k + Tc a_k, up to SG(5, 3)'s error on the stepwise acceleration; the central estimate is
    # (v_k + v_{k+1}) / 2, off by Tc a_k / 2
    off = np.abs(central.qd[inner, 0] - states[inner, 2]).max()
    assert off == pytest.approx(0.5 * TC * np.abs(acceleration[inner]).max(), rel=0.05)
    assert np.abs(backward.qd[inner] - states[inner, 2:]).max() < 0.02 * off
    assert np.abs(backward.qdd[inner, 0] - acceleration[inner]).max() < 1e-3 * np.abs(acceleration).max()


def test_offline_smoothing_window_follows_the_sensor():
    windows = [PendubotSwingUpConfig(sensing=SensingConfig(encoder_bits=b)).resolved().offline.trial_data.smoothing
               for b in (None, 20, 16, 12)]
    sizes = [w.smoothing_window for w in windows]
    assert sizes[0] == 5 and sizes == sorted(sizes) and sizes[-1] > sizes[1]
    assert {(w.polyorder, w.sample_velocity) for w in windows} == {(3, SampleVelocity.BACKWARD)}
    data = TrialDataConfig()
    sensing = SensingConfig(encoder_bits=16)
    w = data.recommended_window(sensing, TC, 50.0)
    noise = lambda window: sensing.acceleration_noise_std(EstimatorConfig(smoothing_window=window, polyorder=3),  # noqa: E731
                                                          TC)
    assert noise(w) <= 0.02 * 50.0 < noise(w - 2)  # the shortest window within 2 % of the acceleration scale
    stated = TrialDataConfig(smoothing=EstimatorConfig(smoothing_window=31, polyorder=3))
    assert stated.resolved(sensing, TC, 50.0) is stated  # a stated smoothing is kept


def test_config_is_trial_settings_plus_groups_and_resolves_the_sensor_rule():
    config = PendubotSwingUpConfig(sensing=SensingConfig(encoder_bits=16))
    assert isinstance(config, TrialSettings) and config.estimator is None and config.actuated.gp is None
    settings = config.trial_settings
    assert type(settings) is TrialSettings
    assert {f.name for f in fields(TrialSettings)} == {"period_s", "sensing", "estimator", "actuated", "criteria"}
    assert all(getattr(settings, f.name) is getattr(config, f.name) for f in fields(TrialSettings))
    # the fields a user states first are at the top, under their names
    top = {f.name for f in fields(PendubotSwingUpConfig)}
    assert {"mismatch", "seed", "max_iterations", "true_parameters", "period_s", "sensing", "disturbances"} <= top
    assert {"planning", "trial_length", "offline"} <= top and len(top) < 25
    resolved = config.resolved()
    a_s = config.actuated.input_scale[4]
    assert resolved.estimator == SensingConfig(encoder_bits=16).recommended_estimator(TC, a_s)
    assert resolved.estimator.smoothing_window is not None  # a 16-bit sensor gets a smoothing window
    assert resolved.actuated.gp.noise_variance == pytest.approx(
        SensingConfig(encoder_bits=16).recommended_noise_variance(resolved.estimator, TC, a_s))
    assert resolved.trial_settings == settings.resolved()  # the loop resolves its trials' settings as they would
    assert resolved.resolved() == resolved and resolved.true_parameters == PendubotParameters()
    assert resolved.offline.passive.gp is not None and resolved.offline.trial_data.smoothing is not None
    ideal = PendubotSwingUpConfig().resolved()
    assert ideal.estimator == EstimatorConfig()
    explicit = PendubotSwingUpConfig(sensing=SensingConfig(encoder_bits=16), estimator=EstimatorConfig()).resolved()
    assert explicit.estimator == EstimatorConfig()  # a stated estimator is kept
    assert pickle.loads(pickle.dumps(resolved)) == resolved
    assert PendubotSwingUpConfig().trial_length.duration(2.0) == 10.0
    assert PendubotSwingUpConfig().trial_length.duration(8.0) == 11.0


def test_paper_preset_changes_only_its_four_settings():
    default, paper = PendubotSwingUpConfig(), PendubotSwingUpConfig.paper()
    assert not paper.offline.trial_data.refit_nominal and paper.actuated.acceleration_input == "measured"
    assert paper.planning.planner.cost is PlannerCost.EFFORT and paper.planning.seed_cost is None
    assert paper.planning.horizons_s == ()
    undo = replace(paper, actuated=default.actuated, offline=default.offline,
                   planning=replace(paper.planning, planner=default.planning.planner, seed_cost=PlannerCost.EFFORT,
                                    horizons_s=(4.0,)))
    assert undo == default
    assert PendubotSwingUpConfig.paper(seed=3, max_iterations=2).seed == 3


def test_the_papers_loop_keeps_its_nominal_model_and_learns_only_the_two_gps():
    session = PendubotLearningSession(PendubotSwingUpConfig.paper(seed=0, max_iterations=3))
    first = session.nominal_parameters
    assert first == initial_nominal_parameters(session.config)  # the perturbed model the loop starts from
    record, learned = run_swingup_trial(session.trial_config(), session.trial_duration_s)
    result = session.finish_record(record, learned, session.config.true_parameters)
    assert not result.success and not session.done  # seed 0: the first trial on the wrong model fails
    # the second plan: the same nominal model (never refitted), corrected by the ε_u of the first trial and the
    # ε_a it learned online, within ε_u's trust region
    assert result.nominal_parameters == first and session.nominal_parameters == first
    policy = session.policy
    assert policy.nominal_parameters == first and policy.passive_gp.n_samples > 0
    assert policy.actuated_gp is learned and learned.n_samples > 0
    assert session.config.planning.trust_region_weight == GP_ONLY_TRUST_REGION_WEIGHT
    # ε_u carries the passive row's basis, so the second trial -- on the same wrong nominal model -- succeeds
    # (the plain GP of the paper needed 5 trials or more on this seed)
    assert isinstance(policy.passive_gp, BasisGaussianProcess) and policy.passive_gp.basis == PASSIVE_BASIS
    record, learned = run_swingup_trial(session.trial_config(), session.trial_duration_s)
    second = session.finish_record(record, learned, session.config.true_parameters)
    assert second.success and second.nominal_parameters == first and session.done


def test_the_trust_region_rule_follows_the_refit():
    assert PendubotSwingUpConfig().resolved().planning.trust_region_weight == 0.0  # the refit corrects the model
    assert PendubotSwingUpConfig.paper().resolved().planning.trust_region_weight == GP_ONLY_TRUST_REGION_WEIGHT
    stated = PendubotSwingUpConfig.paper(planning=ReplanningConfig(trust_region_weight=3.0)).resolved()
    assert stated.planning.trust_region_weight == 3.0
    with pytest.raises(ValueError, match="ReplanningConfig.trust_region_weight"):
        ReplanningConfig(trust_region_weight=-1.0)
    torque = replace(PendubotSwingUpConfig().planning.planner, input_kind="torque")
    with pytest.raises(ValueError, match="residual_variance_weight"):
        ReplanningConfig(planner=torque, trust_region_weight=5.0)


def test_the_compatibility_names_are_gone():
    for old in ("encoder_bits", "perturbation", "estimator_window", "planner", "trial_data", "position_tolerance"):
        with pytest.raises(TypeError, match=old):
            PendubotSwingUpConfig(**{old: None})
    with pytest.raises(TypeError):
        PendubotSwingUpConfig(0.3)  # keyword arguments only
    import fl_drake.experiments as experiments

    assert not hasattr(experiments, "ResidualGPOptions")


@pytest.mark.parametrize(("field", "value"), [
    ("period_s", "1e-3"), ("mismatch", 1.0), ("mismatch", -0.1), ("seed", -1), ("max_iterations", 0),
    ("distribution", "gaussian"), ("learn", "yes"), ("true_parameters", {"m1": 1.0}), ("sensing", 16),
    ("criteria", None), ("planning", None), ("trial_length", 10.0), ("offline", None), ("disturbances", "none"),
])
def test_bad_fields_are_value_errors_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"PendubotSwingUpConfig.{field}"):
        PendubotSwingUpConfig(**{field: value})


@pytest.mark.parametrize(("make", "match"), [
    (lambda: TrialDataConfig(smoothing=EstimatorConfig()), "TrialDataConfig.smoothing: expected None"),
    (lambda: TrialDataConfig(smoothing=7), "TrialDataConfig.smoothing"),
    (lambda: TrialDataConfig(points_per_trial=1), "TrialDataConfig.points_per_trial"),
    (lambda: TrialLengthConfig(balance_duration_s=0.0), "TrialLengthConfig.balance_duration_s"),
    (lambda: TrialLengthConfig(min_duration_s=-1.0), "TrialLengthConfig.min_duration_s"),
    (lambda: SuccessCriteria(height_fraction=1.5), "SuccessCriteria.height_fraction"),
    (lambda: SuccessCriteria(position_tolerance=0.0), "SuccessCriteria.position_tolerance"),
    (lambda: ReplanningConfig(horizons_s=(-1.0,)), "ReplanningConfig.horizons_s"),
    (lambda: ReplanningConfig(seed_cost="cheap"), "ReplanningConfig.seed_cost"),
    (lambda: OfflineLearningConfig(passive=replace(OfflineLearningConfig().passive, input_scale=(1.0,))),
     "OfflineLearningConfig.passive.input_scale"),
    (lambda: TrialSettings(actuated=replace(TrialSettings().actuated, input_scale=(1.0, 2.0))),
     "TrialSettings.actuated.input_scale"),
    (lambda: TrialSettings(sensing=SensingConfig(delay_s=1.5e-3)), "delay_s"),
    (lambda: run_pendubot_swingup("fast"), "config"),
])
def test_bad_groups_are_rejected(make, match):
    with pytest.raises(ValueError, match=match):
        make()
