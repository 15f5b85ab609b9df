"""TorqueResidualTarget: the pair (X, Y) of step k - lag from stored records, against the formula; bad configs."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from fl_drake.models import add_iiwa7
from fl_drake.perturbation import perturb_inertial_parameters
from fl_drake.systems.residual_targets import ResidualTargetConfig, TorqueResidualTarget

N = 7
TC = 1e-3


@pytest.fixture(scope="module")
def nominal():
    plant = MultibodyPlant(0.0)
    add_iiwa7(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    perturb_inertial_parameters(plant, context, 0.2, 5, distribution="signs")
    return plant, context


def _inputs(seed: int = 0):
    rng = np.random.default_rng(seed)
    return {
        "sample": rng.uniform(-1, 1, 3 * N),
        "applied_state": rng.uniform(-1, 1, 2 * N),
        "applied_acceleration": rng.uniform(-3, 3, N),
        "applied_correction": rng.uniform(-2, 2, N),
    }


def _run(target, values, valid=1.0, saturated=0.0, steps=1):
    """Fix the inputs, simulate ``steps`` ticks (records of steps 0..steps-1 stored), return the context at t_steps."""
    context = target.CreateDefaultContext()
    target.get_sample_input_port().FixValue(context, values["sample"])
    target.get_sample_valid_input_port().FixValue(context, [valid])
    target.get_applied_state_input_port().FixValue(context, values["applied_state"])
    target.get_applied_acceleration_input_port().FixValue(context, values["applied_acceleration"])
    target.get_applied_correction_input_port().FixValue(context, values["applied_correction"])
    target.get_applied_saturated_input_port().FixValue(context, [saturated])
    simulator = Simulator(target, context)
    simulator.AdvanceTo(steps * TC)
    return simulator.get_context()


def _pair(target, context):
    return (target.get_training_input_output_port().Eval(context),
            target.get_training_target_output_port().Eval(context),
            target.get_training_valid_output_port().Eval(context)[0])


def _mass_matrix(nominal, q):
    plant, context = nominal
    c = context.Clone()
    plant.SetPositions(c, q)
    return plant.CalcMassMatrix(c)


def test_pair_uses_the_applied_state_measured_acceleration_and_the_stored_command(nominal):
    target = TorqueResidualTarget(*nominal, ResidualTargetConfig(period_s=TC, lag=1))
    values = _inputs()
    context = _run(target, values, steps=1)
    X, Y, valid = _pair(target, context)
    q, qddot = values["applied_state"][:N], values["sample"][2 * N:]
    expected_Y = _mass_matrix(nominal, q) @ (values["applied_acceleration"] - qddot) + values["applied_correction"]
    assert valid == 1.0
    np.testing.assert_allclose(X, np.concatenate((values["applied_state"], qddot)), rtol=0, atol=0)
    np.testing.assert_allclose(Y, expected_Y, rtol=1e-12, atol=1e-12)


def test_sample_state_and_commanded_acceleration_options(nominal):
    config = ResidualTargetConfig(period_s=TC, lag=1, state_source="sample", acceleration_input="commanded")
    target = TorqueResidualTarget(*nominal, config)
    values = _inputs(1)
    X, Y, valid = _pair(target, _run(target, values))
    q, qddot, u = values["sample"][:N], values["sample"][2 * N:], values["applied_acceleration"]
    assert valid == 1.0
    np.testing.assert_array_equal(X, np.concatenate((values["sample"][:2 * N], u)))
    np.testing.assert_allclose(Y, _mass_matrix(nominal, q) @ (u - qddot) + values["applied_correction"], atol=1e-12)


def test_pair_waits_for_lag_steps_of_records(nominal):
    target = TorqueResidualTarget(*nominal, ResidualTargetConfig(period_s=TC, lag=3))
    values = _inputs(2)
    assert _pair(target, _run(target, values, steps=2))[2] == 0.0  # records of steps 0, 1 only: step k-3 missing
    X, _, valid = _pair(target, _run(target, values, steps=3))
    assert valid == 1.0 and np.array_equal(X[:2 * N], values["applied_state"])


def test_invalid_sample_or_saturated_step_gives_an_invalid_zero_pair(nominal):
    target = TorqueResidualTarget(*nominal, ResidualTargetConfig(period_s=TC))
    values = _inputs(3)
    for kwargs in ({"valid": 0.0}, {"saturated": 1.0}):
        X, Y, valid = _pair(target, _run(target, values, **kwargs))
        assert valid == 0.0 and not X.any() and not Y.any()
    keep = TorqueResidualTarget(*nominal, ResidualTargetConfig(period_s=TC, skip_saturated=False))
    assert _pair(keep, _run(keep, values, saturated=1.0))[2] == 1.0


def test_query_is_the_current_state_and_command(nominal):
    target = TorqueResidualTarget(*nominal, ResidualTargetConfig(period_s=TC))
    values = _inputs(4)
    context = _run(target, values, steps=2)
    expected = np.concatenate((values["applied_state"], values["applied_acceleration"]))
    np.testing.assert_array_equal(target.get_query_output_port().Eval(context), expected)
    correction = target.get_applied_correction_input_port().get_index()
    assert not target.HasDirectFeedthrough(correction, target.get_query_output_port().get_index())
    assert not target.HasDirectFeedthrough(correction, target.get_training_target_output_port().get_index())


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"lag": 0}, "ResidualTargetConfig.lag"),
        ({"period_s": -1e-3}, "ResidualTargetConfig.period_s"),
        ({"state_source": "estimate"}, "ResidualTargetConfig.state_source"),
        ({"acceleration_input": "filtered"}, "ResidualTargetConfig.acceleration_input"),
        ({"skip_saturated": 1}, "ResidualTargetConfig.skip_saturated"),
    ],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ResidualTargetConfig(**kwargs)


def test_bad_plant_raises():
    with pytest.raises(ValueError, match="plant: expected a finalized"):
        TorqueResidualTarget(MultibodyPlant(0.0))
