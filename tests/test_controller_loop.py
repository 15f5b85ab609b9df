"""The plant-free controller and its timing contract: ControllerLoop against the Drake-composed simulation.

The true plant is stepped on its own (its own Simulator: discrete at the control period, discrete at half of it,
and continuous behind a zero-order hold), the controller through :class:`ControllerLoop`; the torques equal those
of :func:`build_tracking_diagram` to 1e-9. A one-period slip of the measurements is shown to break the equality.
"""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import ApplySimulatorConfig, Simulator, SimulatorConfig
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ZeroOrderHold

from fl_drake.config import ResidualLearningConfig
from fl_drake.controller import ControllerLoop, build_iiwa_controller
from fl_drake.diagrams import build_tracking_diagram
from fl_drake.experiments import IiwaTrackingConfig

TC = 1e-3
CONTINUOUS = SimulatorConfig(integration_scheme="runge_kutta3", max_step_size=TC / 4, use_error_control=False)


def _composed(config: IiwaTrackingConfig, duration: float) -> dict:
    tracking = build_tracking_diagram(config)
    simulator = Simulator(tracking.diagram)
    if config.plant_time_step == 0.0:
        ApplySimulatorConfig(CONTINUOUS, simulator)
    context = simulator.get_mutable_context()
    tracking.set_initial_state(context)
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    return tracking.logs(context) | {"initial_state": tracking.initial_state}


def _outside_loop(config: IiwaTrackingConfig, duration: float, initial_state: np.ndarray, slip: int = 0):
    """The true plant in its own Simulator (behind a ZOH when continuous) and the controller via ControllerLoop."""
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(config.plant_time_step))
    config.add_model(plant)
    plant.Finalize()
    actuation = plant.get_actuation_input_port()
    if config.plant_time_step == 0.0:
        hold = builder.AddSystem(ZeroOrderHold(TC, plant.num_actuators()))
        builder.Connect(hold.get_output_port(), actuation)
        builder.ExportInput(hold.get_input_port(), "torque")
    else:
        builder.ExportInput(actuation, "torque")
    world = builder.Build()
    simulator = Simulator(world)
    if config.plant_time_step == 0.0:
        ApplySimulatorConfig(CONTINUOUS, simulator)
    context = simulator.get_mutable_context()
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(context), initial_state)
    simulator.Initialize()
    loop = ControllerLoop(build_iiwa_controller(config))
    history = [initial_state[:7]]
    loop.reset(history[0])
    torques = []
    steps = int(round(duration / TC))
    for k in range(steps + 1):
        history.append(plant.GetPositions(plant.GetMyContextFromRoot(context)).copy())
        measured = history[max(len(history) - 1 - slip, 1)]
        torques.append(loop.step(k * TC, measured))
        world.get_input_port(0).FixValue(context, torques[-1])
        if k < steps:
            simulator.AdvanceTo((k + 1) * TC)
    return np.array(torques), loop


@pytest.mark.parametrize(("plant_step", "duration"), [(None, 2.0), (TC / 2, 0.5), (0.0, 0.5)])
def test_the_loop_gives_the_composed_torques(plant_step, duration):
    """Learned controller, 20 % mismatch: the same torques to 1e-9 (discrete at Tc over 2 s, finer, continuous)."""
    # the loop's equality with the composed torques, without the learner's trust region (with it the continuous-plant
    # run ended with 11 GP samples at 0.5 s, not > 100)
    config = IiwaTrackingConfig(duration_s=duration, plant_time_step_s=plant_step,
                                learning=ResidualLearningConfig(extrapolation_limit=0.0))
    logs = _composed(config, duration)
    torques, loop = _outside_loop(config, duration, logs["initial_state"])
    np.testing.assert_allclose(torques, logs["torque"], rtol=0, atol=1e-9)
    assert np.abs(logs["correction"]).max() > 1.0  # the learned ε matters in these torques
    assert loop.controller.gp(loop.context).n_samples > 100


def test_a_one_period_slip_breaks_the_equality():
    """Measurements one period late (what an after-step reader gets) give torques far from the composed ones."""
    config = IiwaTrackingConfig(duration_s=0.3)
    logs = _composed(config, 0.3)
    torques, _ = _outside_loop(config, 0.3, logs["initial_state"], slip=1)
    assert np.abs(torques - logs["torque"]).max() > 1e-3


@pytest.mark.parametrize("controller", ["nominal", "oracle", "pd", "drake_idc"])
def test_every_fl_baseline_holds_its_torque_over_the_step(controller):
    """A plant stepping at Tc/2 reads the controller twice per step: the same torques as the outside loop."""
    config = IiwaTrackingConfig(controller=controller, duration_s=0.2, plant_time_step_s=TC / 2)
    logs = _composed(config, 0.2)
    torques, _ = _outside_loop(config, 0.2, logs["initial_state"])
    np.testing.assert_allclose(torques, logs["torque"], rtol=0, atol=1e-9)


def test_the_torque_is_the_same_before_and_after_the_updates_of_its_tick():
    """Contract item 1 on the controller alone: τ_k read before the updates at t_k equals τ_k read after them."""
    # random positions: the delay search would (rightly) not trust any lag, and learn nothing; pair at the stated lag
    # (and without the inertia-error estimate, whose excitation by random positions would restart the GP at will)
    config = IiwaTrackingConfig(learning=ResidualLearningConfig(max_unannounced_delay_s=0.0, inertia_memory_s=0.0,
                                                                extrapolation_limit=0.0))
    controller = build_iiwa_controller(config)
    simulator = Simulator(controller.diagram)
    context = simulator.get_mutable_context()
    rng = np.random.default_rng(0)
    q = np.asarray(IiwaTrackingConfig().trajectory.center)
    port = controller.get_measured_position_input_port()
    port.FixValue(context, q)
    simulator.Initialize()
    for k in range(40):
        q = q + 1e-3 * rng.standard_normal(7)
        port.FixValue(context, q)
        before = controller.get_torque_output_port().Eval(context).copy()
        simulator.AdvanceTo((k + 0.5) * TC)  # the updates of t_k have run; still inside step k
        after = controller.get_torque_output_port().Eval(context).copy()
        np.testing.assert_array_equal(before, after)
        simulator.AdvanceTo((k + 1) * TC)
    assert controller.gp(context).n_samples > 10  # the GP changed inside those ticks


def test_reset_keeps_what_was_learned_and_a_fresh_loop_starts_from_the_initial_gp():
    config = IiwaTrackingConfig(duration_s=0.1)
    logs = _composed(config, 0.1)
    q = logs["state"][:, :7]
    loop = ControllerLoop(build_iiwa_controller(config))
    loop.reset(q[0])
    for k in range(q.shape[0]):
        loop.step(k * TC, q[k])
    learned = loop.controller.gp(loop.context).n_samples
    assert learned > 50
    loop.reset(q[0], t0=5 * TC)
    assert loop.controller.gp(loop.context).n_samples == learned
    loop.step(5 * TC, q[0])
    fresh = ControllerLoop(loop.controller)  # its own Context: the controller's initial (empty) GP
    assert fresh.controller.gp(fresh.context).n_samples == 0


def test_bad_steps_are_refused_and_nothing_is_learned_from_them():
    config = IiwaTrackingConfig(duration_s=0.05)
    logs = _composed(config, 0.05)
    q = logs["state"][:, :7]
    reference = ControllerLoop(build_iiwa_controller(config))
    tested = ControllerLoop(build_iiwa_controller(config))
    with pytest.raises(ValueError, match=r"ControllerLoop.step.t: expected a step after reset"):
        tested.step(0.0, q[0])
    for loop in (reference, tested):
        loop.reset(q[0])
    for k in range(q.shape[0]):
        if k == 20:
            samples = tested.controller.gp(tested.context).n_samples
            with pytest.raises(ValueError, match=r"ControllerLoop.step.t: expected 0.02 s .*received 0.021"):
                tested.step(0.021, q[k])
            with pytest.raises(ValueError, match=r"ControllerLoop.step.q_measured: expected an array of shape \(7,\)"):
                tested.step(k * TC, q[k][:6])
            with pytest.raises(ValueError, match=r"ControllerLoop.step.q_measured: expected finite values"):
                tested.step(k * TC, np.full(7, np.nan))
            assert tested.controller.gp(tested.context).n_samples == samples
        np.testing.assert_array_equal(tested.step(k * TC, q[k]), reference.step(k * TC, q[k]))
    with pytest.raises(ValueError, match=r"ControllerLoop.reset.t0: expected a whole multiple of the period"):
        tested.reset(q[0], t0=0.0015)
    with pytest.raises(ValueError, match=r"ControllerLoop.reset.q0: expected an array of shape \(7,\)"):
        tested.reset(np.zeros(3))
    with pytest.raises(ValueError, match=r"ControllerLoop.controller: expected a ControllerDiagram"):
        ControllerLoop("iiwa")


@pytest.mark.parametrize(("step", "expected"), [(2e-3, "None, 0 or a whole divisor of period_s = 0.001 s"),
                                                (7e-4, "None, 0 or a whole divisor of period_s = 0.001 s"),
                                                (-1e-3, "a finite number >= 0")])
def test_a_plant_step_that_does_not_divide_the_period_is_refused(step, expected):
    with pytest.raises(ValueError, match=rf"IiwaTrackingConfig.plant_time_step_s: expected {expected}"):
        IiwaTrackingConfig(plant_time_step_s=step)
