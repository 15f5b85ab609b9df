"""The Pendubot's plant-free controller: ControllerLoop against the composed swing-up trial, over a whole trial.

The committed DFKI policy (learned in two trials, ε_a online) swings up on its own true plant; the true plant and its
encoder step in their own Simulator (discrete at the period over the whole 10-s trial, and continuous behind a
zero-order hold), the controller through :class:`ControllerLoop`: the same torques as
:func:`build_swingup_diagram` to 1e-9.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ZeroOrderHold

from fl_drake.controller import ControllerLoop, build_pendubot_controller
from fl_drake.diagrams import build_swingup_diagram
from fl_drake.experiments import SwingUpPolicy
from fl_drake.models import add_pendubot
from fl_drake.world.joint_encoder import JointEncoder

POLICY = Path(__file__).resolve().parent / "data" / "pendubot_policy_v1"  # DFKI C.0's robustness policy, v1
CONTINUOUS = SimulatorConfig(integration_scheme="runge_kutta3", max_step_size=2.5e-4, use_error_control=False)


@pytest.fixture(scope="module")
def policy() -> SwingUpPolicy:
    return SwingUpPolicy.load(POLICY)


def _composed(trial, duration):
    built = build_swingup_diagram(trial)
    simulator = Simulator(built.diagram)
    if trial.plant_time_step == 0.0:
        ApplySimulatorConfig(CONTINUOUS, simulator)
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    logs = {name: sink.FindLog(context) for name, sink in built.loggers.items()}
    return {name: log.data().T for name, log in logs.items()}


def _outside_loop(trial, duration, slip=0):
    """The true Pendubot and its encoder in their own Simulator; the controller through ControllerLoop (``slip``:
    hand it the measurement ``slip`` periods late, what a reader after the plant's step would see the other way)."""
    tc = trial.period_s
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(trial.plant_time_step))
    add_pendubot(plant, trial.true_parameters)
    plant.Finalize()
    encoder = builder.AddSystem(JointEncoder(2, trial.sensing, period_s=tc, seed=trial.seed))
    builder.Connect(plant.get_state_output_port(), encoder.get_plant_state_input_port())
    builder.ExportOutput(encoder.get_measured_position_output_port(), "measured_position")
    if trial.plant_time_step == 0.0:
        hold = builder.AddSystem(ZeroOrderHold(tc, 1))
        builder.Connect(hold.get_output_port(), plant.get_actuation_input_port())
        builder.ExportInput(hold.get_input_port(), "actuation")
    else:
        builder.ExportInput(plant.get_actuation_input_port(), "actuation")
    world = builder.Build()
    simulator = Simulator(world)
    if trial.plant_time_step == 0.0:
        ApplySimulatorConfig(CONTINUOUS, simulator)
    context = simulator.get_mutable_context()
    simulator.Initialize()
    controller = build_pendubot_controller(trial, trial.learn_online, discrete_plant=trial.discrete_plant)
    loop = ControllerLoop(controller)
    measured = world.GetOutputPort("measured_position")
    history = [measured.Eval(context).copy()]
    loop.reset(history[0])
    torques = []
    steps = int(round(duration / tc))
    for k in range(steps + 1):
        history.append(measured.Eval(context).copy())
        tau = loop.step(k * tc, history[max(len(history) - 1 - slip, 1)])
        assert tau[1] == 0.0  # the passive joint's entry
        torques.append(tau[0])
        world.GetInputPort("actuation").FixValue(context, tau[:1])
        if k < steps:
            simulator.AdvanceTo((k + 1) * tc)
    return np.array(torques), loop


@pytest.mark.parametrize(("plant_step", "duration"), [(None, 10.0), (5e-4, 1.0), (0.0, 2.0)])
def test_the_loop_gives_the_composed_swingup_torques(policy, plant_step, duration):
    trial = replace(policy.trial_config(learn_online=True), plant_time_step_s=plant_step)
    logs = _composed(trial, duration)
    torques, loop = _outside_loop(trial, duration)
    np.testing.assert_allclose(torques, logs["torque"][:, 0], rtol=0, atol=1e-9)
    assert loop.controller.gp(loop.context).n_samples > 0
    if duration >= 10.0:  # the policy swings up: the composed trial ends balanced at the top
        final = logs["state"][-1]
        assert abs(np.mod(final[0], 2 * np.pi) - np.pi) < 0.05 and abs(final[1]) < 0.05


def test_a_one_period_slip_breaks_the_equality(policy):
    trial = policy.trial_config(learn_online=True)
    logs = _composed(trial, 1.0)
    torques, _ = _outside_loop(trial, 1.0, slip=1)
    assert np.abs(torques - logs["torque"][:, 0]).max() > 1e-3


def test_build_pendubot_controller_refuses_what_is_not_a_policy(policy):
    with pytest.raises(ValueError, match=r"build_pendubot_controller.policy: expected a SwingUpPolicy or a "
                                         r"SwingUpTrialConfig"):
        build_pendubot_controller("dfki")
    with pytest.raises(ValueError, match=r"build_pendubot_controller.learn_online: expected a bool"):
        build_pendubot_controller(policy, learn_online="yes")
    frozen = build_pendubot_controller(policy, learn_online=False)
    assert not frozen.learners["actuated"].learns
    assert frozen.get_torque_output_port().size() == 2 and frozen.period_s == policy.settings.period_s


def test_the_loop_config_takes_a_finer_or_continuous_plant_and_refuses_other_steps():
    from fl_drake.experiments import PendubotSwingUpConfig

    assert PendubotSwingUpConfig(plant_time_step_s=5e-4).plant_time_step_s == 5e-4
    assert PendubotSwingUpConfig(plant_time_step_s=0.0).plant_time_step_s == 0.0
    with pytest.raises(ValueError, match=r"PendubotSwingUpConfig.plant_time_step_s: expected None, 0 or a whole "
                                         r"divisor of period_s = 0.001 s, received 0.0007"):
        PendubotSwingUpConfig(plant_time_step_s=7e-4)


@pytest.mark.parametrize("t0", [0.0, 4.224, 17.3])
def test_each_step_stores_its_own_measurement_whatever_the_start_time(policy, t0):
    # regression: AdvanceTo(t0 + steps·Tc) can land an ulp beyond the tick Drake schedules, and then ran tick
    # k+1's updates with q_k (after a restart at 4.224 s: a zero velocity estimate, then a doubled one)
    controller = build_pendubot_controller(policy)
    loop = ControllerLoop(controller)
    estimator = controller.systems["estimator"]
    tc = controller.period_s
    q0, rate = np.array([1.0, 0.5]), np.array([3.0, -1.0])
    loop.reset(q0, t0)
    for k in range(400):
        loop.step(t0 + k * tc, q0 + rate * k * tc)
        held = estimator.GetMyContextFromRoot(loop.context).get_discrete_state(0).get_value()
        assert round(held[0]) == round(t0 / tc) + k                  # the tick it stored is this step's
        np.testing.assert_allclose(held[2:4], q0 + rate * k * tc, atol=1e-12)
