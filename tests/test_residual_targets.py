"""TorqueResidualTarget: the pair of step k − lag from step-indexed records, with inputs that change every tick.

Every input is drawn afresh at every tick, so a record of the wrong step (k, k − lag ± 1) gives another value: the
expected pair is formed here from the drawn values of the right steps and the formula of paper eq. (10), averaged
over the estimator's window as the module docstring states (Y = M̂(q)(ū − q̈) + ε̄, ū, ε̄ = Σ w_j u_j, Σ w_j ε_j).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from fl_drake.config import EstimatorConfig, ResidualLearningConfig
from fl_drake.models import add_iiwa7
from fl_drake.perturbation import perturb_inertial_parameters
from fl_drake.residual.residual_targets import TorquePairingConfig, TorqueResidualTarget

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
    """Inputs of tick k fixed before the update at t_k; returns (X, Y, valid) held after each tick."""
    context = target.CreateDefaultContext()
    simulator = Simulator(target, context)
    held = []
    for k, d in enumerate(draws):
        target.get_sample_input_port().FixValue(context, d["sample"])
        target.get_sample_valid_input_port().FixValue(context, d["sample_valid"])
        target.get_applied_input_port().FixValue(context, np.concatenate(
            [d["applied_state"], d["applied_acceleration"], d["applied_correction"], d["requested_force"]]))
        simulator.AdvanceTo((k + 1) * TC)  # handles the update at t_k
        pair = target.get_training_pair_output_port().Eval(context).copy()
        held.append((pair[:3 * N], pair[3 * N:4 * N], pair[4 * N:]))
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
    learning = ResidualLearningConfig(acceleration_input=acceleration_input, state_source=state_source,
                                      max_unannounced_delay_s=0.0)  # the stated lag alone (the search: below)
    config = TorquePairingConfig.for_estimator(estimator, TC, learning, delay_steps=delay)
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
    for k, (X, Y, valid) in enumerate(held):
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


def test_one_port_layout(nominal):
    """Inputs ``sample`` (3n), ``sample_valid`` (1), ``applied`` (5n); outputs ``training_pair`` (4n + 1) and
    ``estimated_delay`` (1)."""
    target = TorqueResidualTarget(*nominal)
    inputs = {target.get_input_port(i).get_name(): target.get_input_port(i).size()
              for i in range(target.num_input_ports())}
    outputs = {target.get_output_port(i).get_name(): target.get_output_port(i).size()
               for i in range(target.num_output_ports())}
    assert inputs == {"sample": 3 * N, "sample_valid": 1, "applied": 5 * N}
    assert outputs == {"training_pair": 4 * N + 1, "estimated_delay": 1}
    assert target.get_applied_input_port().get_name() == "applied"
    assert target.get_sample_input_port().get_name() == "sample"
    assert target.get_sample_valid_input_port().get_name() == "sample_valid"
    assert target.get_training_pair_output_port().get_name() == "training_pair"
    assert target.records.depth == target.config.lag + 1
    assert target.config == TorquePairingConfig()


def test_a_clipped_step_invalidates_the_pairs_whose_window_holds_it(nominal):
    estimator = EstimatorConfig(smoothing_window=5)  # lag 2, window of steps k − 3 … k − 1 (no lag search)
    learning = ResidualLearningConfig()
    target = TorqueResidualTarget(*nominal, TorquePairingConfig.for_estimator(estimator, TC, learning))
    clipped = 10
    held = _simulate(target, _draws(20, saturate_at=clipped))
    valid = np.array([h[2][0] for h in held])
    np.testing.assert_array_equal(np.flatnonzero(valid == 0.0), [0, 1, 2, clipped + 1, clipped + 2, clipped + 3])
    keep = TorqueResidualTarget(*nominal, TorquePairingConfig.for_estimator(
        estimator, TC, ResidualLearningConfig(skip_saturated=False)))
    assert all(h[2][0] == 1.0 for h in _simulate(keep, _draws(20, saturate_at=clipped))[3:])


def test_an_invalid_sample_gives_an_invalid_zero_pair(nominal):
    target = TorqueResidualTarget(*nominal, TorquePairingConfig(period_s=TC))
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
    ("kwargs", "message"),
    [
        ({"lag": 0}, "TorquePairingConfig.lag: expected an int >= 1, received 0"),
        ({"period_s": -1e-3}, "TorquePairingConfig.period_s: expected a finite number > 0 [s], received -0.001"),
        ({"period_s": "1e-3"}, "TorquePairingConfig.period_s: expected a finite number > 0 [s], received '1e-3'"),
        ({"state_source": "estimate"}, "TorquePairingConfig.state_source: expected one of ('applied', 'sample'), "
                                       "received 'estimate'"),
        ({"acceleration_input": "filtered"}, "TorquePairingConfig.acceleration_input: expected one of "
                                             "('measured', 'commanded'), received 'filtered'"),
        ({"skip_saturated": 1}, "TorquePairingConfig.skip_saturated: expected a bool, received 1"),
        ({"acceleration_weights": (0.5, 0.5)}, "TorquePairingConfig.acceleration_weights: expected an odd number "
                                               "2m + 1 of weights with m < lag = 1, received (0.5, 0.5)"),
        ({"lag": 1, "acceleration_weights": (0.2, 0.6, 0.2)}, "TorquePairingConfig.acceleration_weights: expected "
                                                              "an odd number 2m + 1 of weights with m < lag = 1, "
                                                              "received (0.2, 0.6, 0.2)"),
    ],
)
def test_bad_config_raises(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        TorquePairingConfig(**kwargs)


def test_bad_for_estimator_arguments_raise():
    learning = ResidualLearningConfig()
    with pytest.raises(ValueError, match=re.escape("TorquePairingConfig.for_estimator.delay_steps: expected an int "
                                                   ">= 0, received -1")):
        TorquePairingConfig.for_estimator(EstimatorConfig(), TC, learning, delay_steps=-1)
    with pytest.raises(ValueError, match=re.escape("TorquePairingConfig.for_estimator.estimator: expected")):
        TorquePairingConfig.for_estimator({}, TC, learning)


def test_bad_plant_and_config_raise():
    with pytest.raises(ValueError, match="plant: expected a finalized"):
        TorqueResidualTarget(MultibodyPlant(0.0))
    plant = MultibodyPlant(0.0)
    add_iiwa7(plant)
    plant.Finalize()
    with pytest.raises(ValueError, match="TorqueResidualTarget.config"):
        TorqueResidualTarget(plant, None, {"lag": 1})
