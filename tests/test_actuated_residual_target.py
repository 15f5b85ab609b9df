"""ActuatedResidualTarget: one evaluation vs an independent formula, the record timing, and the closed-loop pairing."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from fl_drake.diagrams.swingup import build_swingup_diagram
from fl_drake.learning.gaussian_process import GPConfig, OnlineGaussianProcess, SquaredExponentialKernel
from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.perturbation import perturb_inertial_parameters
from fl_drake.planning.residual_dynamics import PendubotDynamics, pendubot_parameters_from_plant
from fl_drake.systems.actuated_residual_target import ActuatedResidualTarget, ActuatedResidualTargetConfig
from fl_drake.systems.finite_difference import FiniteDifferenceConfig
from fl_drake.systems.trajectory_stabilizer import TrajectoryStabilizer


def _nominal(mismatch: float):
    plant = MultibodyPlant(0.0)
    add_pendubot(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    perturb_inertial_parameters(plant, context, mismatch, 1, distribution="signs")
    return plant, context


def test_target_formula_uses_the_stored_record_of_the_sample_step():
    plant, context = _nominal(0.3)
    target = ActuatedResidualTarget(plant, context, ActuatedResidualTargetConfig(lag=2))
    closed = PendubotDynamics(pendubot_parameters_from_plant(plant, context))
    ctx = target.CreateDefaultContext()
    sample = np.array([0.4, -0.3, 1.2, -0.7, 3.0, -5.0])
    target.get_sample_input_port().FixValue(ctx, sample)
    target.get_sample_valid_input_port().FixValue(ctx, [1.0])
    target.get_applied_actuation_input_port().FixValue(ctx, [9.0])  # the current step's: must not be used
    target.get_acceleration_command_input_port().FixValue(ctx, [7.0])
    # records newest first: step k-1 = (1.5, 2.0), step k-2 = (0.8, 4.0)
    ctx.SetDiscreteState(np.array([2.0, 1.5, 2.0, 0.8, 4.0]))
    m_bar, n_bar = closed.reduced_actuated_terms(sample[:4])
    expected = 0.8 - m_bar * 3.0 - n_bar
    assert target.get_training_target_output_port().Eval(ctx)[0] == pytest.approx(expected, rel=1e-10)
    assert np.allclose(target.get_training_input_output_port().Eval(ctx), [0.4, -0.3, 1.2, -0.7, 3.0])
    assert target.get_training_valid_output_port().Eval(ctx)[0] == 1.0
    ctx.SetDiscreteState(np.array([1.0, 1.5, 2.0, 0.0, 0.0]))  # only one record: not valid yet for lag 2
    assert target.get_training_valid_output_port().Eval(ctx)[0] == 0.0
    config = ActuatedResidualTargetConfig(lag=2, acceleration_input="commanded")
    commanded = ActuatedResidualTarget(plant, context, config)
    c2 = commanded.CreateDefaultContext()
    commanded.get_sample_input_port().FixValue(c2, sample)
    c2.SetDiscreteState(np.array([2.0, 1.5, 2.0, 0.8, 4.0]))
    assert commanded.get_training_input_output_port().Eval(c2)[4] == 4.0


def test_closed_loop_pairs_are_exact_with_the_true_model():
    """With nominal = true model, Y_a must vanish for every sample: only the correctly delayed torque does that."""
    plant, context = _nominal(0.0)
    times = np.linspace(0.0, 0.6, 61)
    states = np.column_stack([0.3 * np.sin(3 * times), np.zeros_like(times), 0.9 * np.cos(3 * times),
                              np.zeros_like(times)])
    commands = (-2.7 * np.sin(3 * times))[:, None]
    gains = np.tile(np.array([[[20.0, 0.0, 5.0, 0.0]]]), (times.size, 1, 1))
    stabilizer = TrajectoryStabilizer(times, states, commands, gains, states[-1], gains[-1])
    gp = OnlineGaussianProcess(5, 1, SquaredExponentialKernel((1.0,) * 5), GPConfig(capacity=1000))
    trial = build_swingup_diagram(PendubotParameters(), plant, context, stabilizer, gp,
                                  estimator=FiniteDifferenceConfig(sample_velocity="backward"))
    simulator = Simulator(trial.diagram)
    simulator.AdvanceTo(0.5)
    data = trial.learner.gp_in(trial.learner.GetMyContextFromRoot(simulator.get_context()))
    assert data.n_samples > 400
    # pairing a sample with the torque of a neighbouring step would err by |τ_k − τ_{k±1}|: the pairs are far better
    torque = trial.actuation_log.FindLog(simulator.get_context()).data()[0]
    step_change = np.abs(np.diff(torque)).max()
    assert np.abs(data.Y).max() < 2.5e-4  # discrete-plant O(Tc) terms (implicit joint damping) remain
    assert np.abs(data.Y).max() < 0.1 * step_change


def test_bad_config_is_rejected():
    with pytest.raises(ValueError, match="lag"):
        ActuatedResidualTargetConfig(lag=0)
    with pytest.raises(ValueError, match="acceleration_input"):
        ActuatedResidualTargetConfig(acceleration_input="guessed")
