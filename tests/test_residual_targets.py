"""TorqueResidualTarget: the pair of step k − lag from step-indexed records, with inputs that change every tick.

Every input is drawn afresh at every tick, so a record of the wrong step (k, k − lag ± 1) gives another value: the
expected pair is formed here from the drawn values of the right steps and the formula of paper eq. (10), averaged
over the estimator's window as the module docstring states (Y = M̂(q)(ū − q̈) + ε̄, ū, ε̄ = Σ w_j u_j, Σ w_j ε_j).
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from fl_drake.config import EstimatorConfig, ResidualLearningConfig
from fl_drake.config.sensing import causal_slope_weights, fir_weights
from fl_drake.models import add_iiwa7
from fl_drake.perturbation import perturb_inertial_parameters
from fl_drake.residual.residual_targets import ResidualTargetConfig, TorqueResidualTarget
from fl_drake.residual.torque_residual_sampler import TorqueResidualSampler

N = 7
TC = 1e-3
LIMITS = np.array([176.0, 176.0, 110.0, 110.0, 110.0, 40.0, 40.0])  # the iiwa 7's effort limits [N·m]


@pytest.fixture(scope="module")
def nominal():
    plant = MultibodyPlant(0.0)
    add_iiwa7(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    perturb_inertial_parameters(plant, context, 0.2, 5, distribution="signs")
    return plant, context


def _draws(ticks: int, seed: int = 0, saturate_at: int | None = None) -> list[dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    draws = []
    for k in range(ticks):
        requested = rng.uniform(-0.5, 0.5, N) * LIMITS
        if k == saturate_at:
            requested[5] = 1.01 * LIMITS[5]
        draws.append({"sample": rng.uniform(-1, 1, 3 * N), "applied_state": rng.uniform(-1, 1, 2 * N),
                      "applied_acceleration": rng.uniform(-3, 3, N), "applied_correction": rng.uniform(-2, 2, N),
                      "requested_force": requested, "sample_valid": np.array([1.0])})
    return draws


def _simulate(target: TorqueResidualTarget, draws: list[dict[str, np.ndarray]]) -> list[tuple]:
    """Inputs of tick k fixed before the update at t_k; returns (X, Y, valid, query) held after each tick."""
    context = target.CreateDefaultContext()
    simulator = Simulator(target, context)
    held = []
    for k, values in enumerate(draws):
        for name, value in values.items():
            target.GetInputPort(name).FixValue(context, value)
        simulator.AdvanceTo((k + 1) * TC)  # handles the update at t_k
        held.append(tuple(target.GetOutputPort(name).Eval(context).copy()
                          for name in ("training_input", "training_target", "training_valid", "query")))
    return held


def _mass_matrix(nominal, q):
    plant, context = nominal
    c = context.Clone()
    plant.SetPositions(c, q)
    return plant.CalcMassMatrix(c)


@pytest.mark.parametrize(("estimator", "acceleration_input", "state_source", "delay"), [
    (EstimatorConfig(), "commanded", "applied", 0),
    (EstimatorConfig(), "measured", "sample", 0),
    (EstimatorConfig(smoothing_window=5), "commanded", "applied", 0),
    (EstimatorConfig(smoothing_window=9), "measured", "applied", 2),
])
def test_pair_of_step_k_minus_lag_with_the_window_average(nominal, estimator, acceleration_input, state_source,
                                                          delay):
    learning = ResidualLearningConfig(acceleration_input=acceleration_input, state_source=state_source)
    config = ResidualTargetConfig.for_estimator(estimator, TC, learning, delay_steps=delay)
    lag = estimator.lag + delay
    assert config.lag == lag
    # Weights of the steps k − lag − m … k − lag + m (oldest first): the SG q̈ written on second differences.
    weights = {1: [1.0], 3: [2 / 7, 3 / 7, 2 / 7]}.get(estimator.history_length - 2)
    if weights is not None:
        np.testing.assert_allclose(config.acceleration_weights, weights, rtol=1e-12)
    w = np.asarray(config.acceleration_weights)
    m = w.size // 2
    target = TorqueResidualTarget(*nominal, config)
    draws = _draws(30, seed=estimator.history_length + delay)
    held = _simulate(target, draws)
    first = lag + m  # the first tick whose window of records is complete
    for k, (X, Y, valid, query) in enumerate(held):
        np.testing.assert_array_equal(query, np.concatenate((draws[k]["applied_state"],
                                                             draws[k]["applied_acceleration"])))
        if k < first:
            assert valid[0] == 0.0 and not X.any() and not Y.any()
            continue
        j = k - lag
        steps = range(j - m, j + m + 1)
        u_bar = sum(wi * draws[s]["applied_acceleration"] for wi, s in zip(w, steps, strict=True))
        eps_bar = sum(wi * draws[s]["applied_correction"] for wi, s in zip(w, steps, strict=True))
        sample = draws[k]["sample"]
        state = draws[j]["applied_state"] if state_source == "applied" else sample[:2 * N]
        qddot = sample[2 * N:]
        acceleration = qddot if acceleration_input == "measured" else draws[j]["applied_acceleration"]
        assert valid[0] == 1.0
        np.testing.assert_array_equal(X, np.concatenate((state, acceleration)))
        np.testing.assert_allclose(Y, _mass_matrix(nominal, state[:N]) @ (u_bar - qddot) + eps_bar,
                                   rtol=1e-12, atol=1e-12)


def test_packed_applied_input_gives_the_same_pairs(nominal):
    config = ResidualTargetConfig.for_estimator(EstimatorConfig(smoothing_window=5), TC, ResidualLearningConfig())
    draws = _draws(15, seed=3, saturate_at=9)
    reference = _simulate(TorqueResidualTarget(*nominal, config), draws)
    assert [h[2][0] for h in reference].count(1.0) > 5
    packed = TorqueResidualTarget(*nominal, config, packed_applied=True)
    stacked = [{"sample": d["sample"], "sample_valid": d["sample_valid"], "applied": np.concatenate(
        [d["applied_state"], d["applied_acceleration"], d["applied_correction"], d["requested_force"]])}
        for d in draws]
    for got, expected in zip(_simulate(packed, stacked), reference, strict=True):
        for a, b in zip(got, expected, strict=True):
            np.testing.assert_array_equal(a, b)
    with pytest.raises(RuntimeError, match="applied_state is not declared"):
        packed.get_applied_state_input_port()


def _simulate_sampler(sampler, initial, draws):
    """Fix ``initial`` as the measured position for the initialization event, then the draws of tick k before the
    update at t_k (its measured position stands for the plant's q_{k+1}); returns (estimate, pair) after each tick."""
    context = sampler.CreateDefaultContext()
    simulator = Simulator(sampler, context)
    sampler.get_measured_position_input_port().FixValue(context, initial)
    for name in ("applied_state", "applied_acceleration", "applied_correction", "requested_force"):
        sampler.GetInputPort(name).FixValue(context, draws[0][name])
    simulator.Initialize()
    held = []
    for k, values in enumerate(draws):
        for name, value in values.items():
            sampler.GetInputPort(name).FixValue(context, value)
        simulator.AdvanceTo((k + 1) * TC)  # handles the update at t_k
        held.append((sampler.get_estimated_state_output_port().Eval(context).copy(),
                     sampler.get_training_pair_output_port().Eval(context).copy()))
    return held


@pytest.mark.parametrize(("estimator", "delay"), [(EstimatorConfig(), 0), (EstimatorConfig(smoothing_window=5), 0),
                                                  (EstimatorConfig(smoothing_window=7), 2)])
def test_the_sampler_holds_the_next_estimate_and_the_pair_of_step_k_plus_1_minus_lag(nominal, estimator, delay):
    """Read at t_k after the plant's step, the measured p_k is the position at t_{k+1}: the held estimate is
    (p_k, (p_k − p_{k−1}) / Tc), and the pair is of step j = k + 1 − lag: the FIR sample of the last H positions,
    X = (q̂, q̂̇, u) recorded at step j, Y = M̂(q̂_j)(ū − q̈) + ε̄ over the steps j − m … j + m."""
    config = ResidualTargetConfig.for_estimator(estimator, TC, ResidualLearningConfig(), delay_steps=delay)
    sampler = TorqueResidualSampler(*nominal, estimator, config)
    assert not any(sampler.HasDirectFeedthrough(i, sampler.get_estimated_state_output_port().get_index())
                   for i in range(sampler.num_input_ports()))
    rng = np.random.default_rng(11)
    draws = _draws(30, seed=4)
    initial = rng.uniform(-1, 1, N)
    positions = [initial]
    for values in draws:
        values.pop("sample"), values.pop("sample_valid")
        positions.append(positions[-1] + rng.uniform(-1e-3, 1e-3, N))
        values["measured_position"] = positions[-1]
    held = _simulate_sampler(sampler, initial, draws)
    weights = fir_weights(estimator, TC)  # (3, H), newest first
    history = weights.shape[1]
    average = np.asarray(config.acceleration_weights)  # oldest first
    m = average.size // 2
    lag = config.lag
    for k, (estimate, pair) in enumerate(held):
        p = positions[k + 1]  # the position read at t_k
        np.testing.assert_allclose(estimate, np.concatenate([p, (p - positions[k]) / TC]), rtol=1e-12, atol=1e-9)
        if k < max(history, lag + m) - 1:
            assert pair[-1] == 0.0 and not pair.any()
            continue
        j = k + 1 - lag
        window = np.array([positions[k + 1 - i] for i in range(history)])
        qddot = (weights @ window)[2]
        steps = range(j - m, j + m + 1)
        u_bar = sum(w * draws[s]["applied_acceleration"] for w, s in zip(average, steps, strict=True))
        eps_bar = sum(w * draws[s]["applied_correction"] for w, s in zip(average, steps, strict=True))
        state = draws[j]["applied_state"]
        assert pair[-1] == 1.0
        np.testing.assert_array_equal(pair[:3 * N], np.concatenate([state, draws[j]["applied_acceleration"]]))
        np.testing.assert_allclose(pair[3 * N:4 * N], _mass_matrix(nominal, state[:N]) @ (u_bar - qddot) + eps_bar,
                                   rtol=1e-9, atol=1e-6)


def test_the_sampler_velocity_filter_is_the_causal_fir_once_enough_samples_exist(nominal):
    """Quadratic least-squares slope over 9 samples: exact on positions quadratic in time; the backward difference
    while fewer than 9 samples exist."""
    velocity = causal_slope_weights(9, 2, TC)
    config = ResidualTargetConfig.for_estimator(EstimatorConfig(), TC, ResidualLearningConfig())
    sampler = TorqueResidualSampler(*nominal, EstimatorConfig(), config, velocity)
    a, b, c = np.linspace(-0.5, 0.5, N), np.linspace(1.0, -1.0, N), np.linspace(-3.0, 2.0, N)
    position = lambda t: a + b * t + c * t**2  # noqa: E731
    draws = _draws(20, seed=5)
    for k, values in enumerate(draws):
        values.pop("sample"), values.pop("sample_valid")
        values["measured_position"] = position((k + 1) * TC)
    held = _simulate_sampler(sampler, position(0.0), draws)
    for k, (estimate, _pair) in enumerate(held):
        t = (k + 1) * TC
        np.testing.assert_allclose(estimate[:N], position(t), rtol=0, atol=1e-15)
        expected = b + 2 * c * t if k + 1 >= 9 else (position(t) - position(t - TC)) / TC
        np.testing.assert_allclose(estimate[N:], expected, rtol=0, atol=1e-9)
    assert np.abs(held[3][0][N:] - (b + 2 * c * 4 * TC)).max() > 1e-4  # the backward difference is not exact


def test_a_clipped_step_invalidates_the_pairs_whose_window_holds_it(nominal):
    estimator = EstimatorConfig(smoothing_window=5)  # lag 2, window of steps k − 3 … k − 1
    learning = ResidualLearningConfig()
    target = TorqueResidualTarget(*nominal, ResidualTargetConfig.for_estimator(estimator, TC, learning))
    clipped = 10
    held = _simulate(target, _draws(20, saturate_at=clipped))
    valid = np.array([h[2][0] for h in held])
    np.testing.assert_array_equal(np.flatnonzero(valid == 0.0), [0, 1, 2, clipped + 1, clipped + 2, clipped + 3])
    keep = TorqueResidualTarget(*nominal, ResidualTargetConfig.for_estimator(
        estimator, TC, ResidualLearningConfig(skip_saturated=False)))
    assert all(h[2][0] == 1.0 for h in _simulate(keep, _draws(20, saturate_at=clipped))[3:])


def test_an_invalid_sample_gives_an_invalid_zero_pair(nominal):
    target = TorqueResidualTarget(*nominal, ResidualTargetConfig(period_s=TC))
    draws = _draws(6)
    draws[4]["sample_valid"] = np.array([0.0])
    held = _simulate(target, draws)
    assert [h[2][0] for h in held] == [0.0, 1.0, 1.0, 1.0, 0.0, 1.0]
    assert not held[4][0].any() and not held[4][1].any()


def test_outputs_are_held_state_without_feedthrough(nominal):
    target = TorqueResidualTarget(*nominal)
    for i in range(target.num_input_ports()):
        for j in range(target.num_output_ports()):
            assert not target.HasDirectFeedthrough(i, j)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lag": 0}, "ResidualTargetConfig.lag"),
        ({"period_s": -1e-3}, "ResidualTargetConfig.period_s"),
        ({"period_s": "1e-3"}, "ResidualTargetConfig.period_s"),
        ({"state_source": "estimate"}, "ResidualTargetConfig.state_source"),
        ({"acceleration_input": "filtered"}, "ResidualTargetConfig.acceleration_input"),
        ({"skip_saturated": 1}, "ResidualTargetConfig.skip_saturated"),
        ({"acceleration_weights": (0.5, 0.5)}, "ResidualTargetConfig.acceleration_weights"),
        ({"lag": 1, "acceleration_weights": (0.2, 0.6, 0.2)}, "ResidualTargetConfig.acceleration_weights"),
    ],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ResidualTargetConfig(**kwargs)


def test_bad_plant_and_config_raise():
    with pytest.raises(ValueError, match="plant: expected a finalized"):
        TorqueResidualTarget(MultibodyPlant(0.0))
    plant = MultibodyPlant(0.0)
    add_iiwa7(plant)
    plant.Finalize()
    with pytest.raises(ValueError, match="TorqueResidualTarget.config"):
        TorqueResidualTarget(plant, None, {"lag": 1})


def test_the_base_and_its_config_keep_their_residual_targets_import_path():
    from fl_drake.residual import residual_targets, torque_residual_target_base

    assert residual_targets.TorqueResidualTargetBase is torque_residual_target_base.TorqueResidualTargetBase
    assert residual_targets.ResidualTargetConfig is torque_residual_target_base.ResidualTargetConfig
    assert issubclass(TorqueResidualTarget, residual_targets.TorqueResidualTargetBase)
    assert issubclass(TorqueResidualSampler, residual_targets.TorqueResidualTargetBase)
