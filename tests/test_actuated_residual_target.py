"""ActuatedResidualTarget: records of varying inputs looked up by step, Y_a vs the closed form, the closed loop."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.systems.analysis import Simulator

from fl_drake.config import EstimatorConfig, ResidualLearningConfig
from fl_drake.diagrams.swingup import SwingUpTrialConfig, build_swingup_diagram, nominal_pendubot_plant
from fl_drake.experiments.pendubot_settings import TrialSettings
from fl_drake.learning import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.models import PendubotParameters
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.planning.stabilization import FeedbackSchedule
from fl_drake.residual.actuated_residual_target import ActuatedPairingConfig, ActuatedResidualTarget

TC = 1e-3
NOMINAL = PendubotParameters(m2=0.65, I2=0.9 * PendubotParameters().I2, b1=0.01)


def _step_inputs(k: int) -> dict[str, np.ndarray]:
    """Inputs that differ at every step, so a record of the wrong step gives another Y_a."""
    return {"state": np.array([0.3 + 0.01 * k, -0.2 + 0.02 * k, 1.0 - 0.1 * k, 0.5 + 0.05 * k]),
            "actuation": np.array([0.4 + 0.3 * k]), "command": np.array([2.0 - 0.5 * k]),
            "saturated": np.array([float(k == 3)])}


def _drive(target: ActuatedResidualTarget, steps: int) -> tuple[Simulator, object]:
    """Run the target's own periodic update at t_0 … t_{steps−1} with the inputs of each step; end inside the last."""
    simulator = Simulator(target)
    context = simulator.get_mutable_context()
    target.get_sample_input_port().FixValue(context, np.zeros(6))
    target.get_sample_valid_input_port().FixValue(context, [1.0])
    for k in range(steps):
        values = _step_inputs(k)
        target.get_applied_state_input_port().FixValue(context, values["state"])
        target.get_applied_actuation_input_port().FixValue(context, values["actuation"])
        target.get_acceleration_command_input_port().FixValue(context, values["command"])
        target.get_applied_saturated_input_port().FixValue(context, values["saturated"])
        simulator.AdvanceTo((k + 0.5) * TC)  # processes the update at t_k, ends within step k
    return simulator, context


@pytest.mark.parametrize("discrete_plant", [True, False])
@pytest.mark.parametrize("lag", [1, 2])
def test_pair_uses_the_record_of_the_samples_step_and_the_closed_form_terms(lag, discrete_plant):
    """The record of the sample's step k − lag; on a continuous plant (``discrete_plant=False``) with the mean of
    the actuations of that step and the one before (the two halves of the central stencil)."""
    plant, context = nominal_pendubot_plant(NOMINAL)
    target = ActuatedResidualTarget(plant, context, ActuatedPairingConfig(TC, lag, discrete_plant=discrete_plant))
    simulator, ctx = _drive(target, 6)
    sample = np.array([0.4, -0.3, 1.2, -0.7, 3.0, -5.0])
    target.get_sample_input_port().FixValue(ctx, sample)
    record = _step_inputs(5 - lag)  # now in step 5: the sample is of step 5 − lag
    m_bar, n_bar = PendubotDynamics(NOMINAL).reduced_actuated_terms(record["state"])  # closed form, not the plant
    actuation = record["actuation"][0] if discrete_plant else 0.5 * (
        record["actuation"][0] + _step_inputs(4 - lag)["actuation"][0])
    expected = actuation - m_bar * sample[4] - n_bar
    assert target.get_training_pair_output_port().Eval(ctx)[5] == pytest.approx(expected, rel=1e-10)
    assert np.allclose(target.get_training_pair_output_port().Eval(ctx)[:5], np.r_[record["state"], sample[4]])
    assert target.get_training_pair_output_port().Eval(ctx)[6] == 1.0
    neighbour = _step_inputs(5 - lag + 1)["actuation"][0] - m_bar * sample[4] - n_bar
    assert abs(neighbour - expected) > 0.1  # the test can tell the record of step k − lag from its neighbour


def test_commanded_input_sample_state_and_saturated_steps():
    plant, context = nominal_pendubot_plant(NOMINAL)
    config = ActuatedPairingConfig(TC, 1, acceleration_input="commanded", state_source="sample",
                                   skip_saturated=True, discrete_plant=True)
    target = ActuatedResidualTarget(plant, context, config)
    sample = np.array([0.4, -0.3, 1.2, -0.7, 3.0, -5.0])
    simulator, ctx = _drive(target, 3)  # in step 2: the record of step 1
    target.get_sample_input_port().FixValue(ctx, sample)
    m_bar, n_bar = PendubotDynamics(NOMINAL).reduced_actuated_terms(sample[:4])
    assert target.get_training_pair_output_port().Eval(ctx)[5] == pytest.approx(
        _step_inputs(1)["actuation"][0] - m_bar * 3.0 - n_bar, rel=1e-10)
    assert target.get_training_pair_output_port().Eval(ctx)[4] == _step_inputs(1)["command"][0]
    simulator, ctx = _drive(target, 5)  # in step 4: the record of step 3 was clipped
    assert target.get_training_pair_output_port().Eval(ctx)[6] == 0.0


def test_no_record_of_the_samples_step_is_not_valid():
    plant, context = nominal_pendubot_plant(NOMINAL)
    target = ActuatedResidualTarget(plant, context, ActuatedPairingConfig(TC, 2, discrete_plant=True))
    _, ctx = _drive(target, 2)  # in step 1: step −1 was never stored
    assert target.get_training_pair_output_port().Eval(ctx)[6] == 0.0
    assert target.records.depth == 3
    continuous = ActuatedResidualTarget(plant, context, ActuatedPairingConfig(TC, 2))
    assert continuous.records.depth == 4  # the record before the sample's step too
    _, ctx = _drive(continuous, 3)  # in step 2: the sample's step 0 is stored, step −1 (its first half) is not
    assert continuous.get_training_pair_output_port().Eval(ctx)[6] == 0.0
    _, ctx = _drive(continuous, 4)
    assert continuous.get_training_pair_output_port().Eval(ctx)[6] == 1.0


def _schedule() -> FeedbackSchedule:
    times = np.linspace(0.0, 0.6, 61)
    states = np.column_stack([0.3 * np.sin(3 * times), np.zeros_like(times), 0.9 * np.cos(3 * times),
                              np.zeros_like(times)])
    gains = np.tile(np.array([[[20.0, 0.0, 5.0, 0.0]]]), (times.size, 1, 1))
    return FeedbackSchedule(times=times, states=states, commands=(-2.7 * np.sin(3 * times))[:, None],
                            torques=np.zeros((times.size, 1)), gains=gains, goal_state=states[-1], goal_gain=gains[-1])


@pytest.mark.parametrize("acceleration_input", ["measured", "commanded"])
def test_closed_loop_pairs_are_exact_with_the_true_model(acceleration_input):
    """With nominal = true model, Y_a must vanish for every sample: only the correctly delayed torque does that."""
    params = PendubotParameters()
    gp = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((1.0,) * 5), GPConfig(capacity=1000))
    settings = TrialSettings(estimator=EstimatorConfig(), actuated=ResidualLearningConfig(
        acceleration_input=acceleration_input, skip_saturated=False))
    trial = build_swingup_diagram(SwingUpTrialConfig(
        true_parameters=params, nominal_parameters=params, schedule=_schedule(), actuated_gp=gp, settings=settings))
    simulator = Simulator(trial.diagram)
    simulator.AdvanceTo(0.5)
    data = trial.learner.gp_in(trial.learner.GetMyContextFromRoot(simulator.get_context()))
    assert data.n_samples >= 350  # 500 ticks; the delay search trusts a lag after the first ~0.1 s
    # pairing a sample with the torque of a neighbouring step would err by |τ_k − τ_{k±1}|: the pairs are far better
    torque = trial.loggers["torque"].FindLog(simulator.get_context()).data()[0]
    step_change = np.abs(np.diff(torque)).max()
    assert np.abs(data.Y).max() < 2.5e-4  # discrete-plant O(Tc) terms (implicit joint damping) remain
    assert np.abs(data.Y).max() < 0.1 * step_change


def test_on_a_continuous_plant_the_mean_of_two_torques_is_the_exact_pair():
    """The true model behind a zero-order hold (a continuous plant, ``plant_time_step_s=0``): the pairs use the mean
    of the actuations of the two steps the sample's stencil spans, and Y_a stays far below half the largest
    step-to-step torque change -- the error of pairing with the sample's own step (Y_a would be off by
    ½ (τ_s − τ_{s−1}))."""
    params = PendubotParameters()
    gp = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((1.0,) * 5), GPConfig(capacity=1000))
    settings = TrialSettings(estimator=EstimatorConfig(), actuated=ResidualLearningConfig(skip_saturated=False))
    config = SwingUpTrialConfig(true_parameters=params, nominal_parameters=params, schedule=_schedule(),
                                actuated_gp=gp, settings=settings, plant_time_step_s=0.0)
    assert not config.discrete_plant
    trial = build_swingup_diagram(config)
    simulator = Simulator(trial.diagram)
    simulator.AdvanceTo(0.5)
    data = trial.learner.gp_in(trial.learner.GetMyContextFromRoot(simulator.get_context()))
    assert data.n_samples >= 350  # 500 ticks; the delay search trusts a lag after the first ~0.1 s
    torque = trial.loggers["torque"].FindLog(simulator.get_context()).data()[0]
    half_step_change = 0.5 * np.abs(np.diff(torque)).max()
    assert np.abs(data.Y).max() < 0.1 * half_step_change, (np.abs(data.Y).max(), half_step_change)


def test_bad_config_is_rejected():
    with pytest.raises(ValueError, match="ActuatedPairingConfig.lag"):
        ActuatedPairingConfig(lag=0)
    with pytest.raises(ValueError, match="ActuatedPairingConfig.acceleration_input"):
        ActuatedPairingConfig(acceleration_input="guessed")
    with pytest.raises(ValueError, match="ActuatedPairingConfig.period_s"):
        ActuatedPairingConfig(period_s="1e-3")
    with pytest.raises(ValueError, match="config"):
        ActuatedResidualTarget(nominal_pendubot_plant(NOMINAL)[0], None, config="fast")


def test_config_for_an_estimator_adds_the_stated_delay_to_its_lag():
    estimator = EstimatorConfig(smoothing_window=7, polyorder=2)
    learning = ResidualLearningConfig(acceleration_input="commanded")
    config = ActuatedPairingConfig.for_estimator(estimator, 1e-3, learning, delay_steps=3)
    assert config.lag == estimator.lag + 3
    assert config.acceleration_input == "commanded" and config.skip_saturated == learning.skip_saturated
    with pytest.raises(ValueError, match="delay_steps"):
        ActuatedPairingConfig.for_estimator(estimator, 1e-3, learning, delay_steps=-1)
