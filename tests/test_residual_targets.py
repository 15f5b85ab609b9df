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
from fl_drake.models import add_iiwa7
from fl_drake.perturbation import perturb_inertial_parameters
from fl_drake.systems.residual_targets import ResidualTargetConfig, TorqueResidualTarget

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
