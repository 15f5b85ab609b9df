"""make_drake_idc: equals our FL (computed torque, ε = 0) on fixed inputs, only C++ blocks, closed loop, bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import damped_two_link_urdf, iiwa_plant, pendubot_plant, signs_perturbed_context, two_link_plant
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput

from fl_drake.controller.drake_idc import make_drake_idc
from fl_drake.controller.feedback_linearization import FLGains
from fl_drake.controller.fl_law import FeedbackLinearizationLaw
from fl_drake.controller.trajectory_source import SinusoidalTrajectory, SinusoidalTrajectoryConfig
from fl_drake.models import add_iiwa7

N = 7
VARIANTS = (True, False)
# The damped two-link arm (damping: a force element of the nominal model n̂), actuators in reverse order.
DAMPED_TWO_LINK = damped_two_link_urdf(actuator_order=(2, 1))


def _nominal(seed: int = 5):
    plant = iiwa_plant()
    return plant, signs_perturbed_context(plant, seed)


def _eval_idc(idc, x, desired):
    context = idc.CreateDefaultContext()
    idc.GetInputPort("estimated_state").FixValue(context, x)
    idc.GetInputPort("desired_state").FixValue(context, desired)
    return tuple(idc.GetOutputPort(name).Eval(context) for name in ("actuation", "generalized_force",
                                                                     "commanded_acceleration"))


def _eval_fl(fl, x, desired):
    context = fl.CreateDefaultContext()
    fl.get_estimated_state_input_port().FixValue(context, x)
    fl.get_desired_state_input_port().FixValue(context, desired)
    fl.get_correction_input_port().FixValue(context, np.zeros(fl.get_correction_input_port().size()))
    return (fl.get_actuation_output_port().Eval(context), fl.get_generalized_force_output_port().Eval(context),
            fl.get_commanded_acceleration_output_port().Eval(context),
            float(np.any(np.abs(fl.get_requested_force_output_port().Eval(context)) > fl.effort_limits)))


def _leaf_systems(system):
    if isinstance(system, Diagram):
        for child in system.GetSystems():
            yield from _leaf_systems(child)
    else:
        yield system


@pytest.mark.parametrize("with_pid_integrator", VARIANTS)
def test_actuation_equals_our_fl_controller_on_fixed_inputs(with_pid_integrator):
    plant, context = _nominal()
    gains = FLGains(kp=(80.0, 90, 100, 110, 120, 130, 140), kd=18.0)
    idc = make_drake_idc(plant, context, gains, with_pid_integrator=with_pid_integrator)
    fl = FeedbackLinearizationLaw(plant, context, gains, "computed_torque")
    rng = np.random.default_rng(0)
    saturated = []
    for scale in (1.0, 1.0, 300.0):  # the last one drives joints into the effort limits
        x = np.concatenate((rng.uniform(-1.5, 1.5, N), rng.uniform(-1, 1, N)))
        desired = np.concatenate((x[:N] + rng.uniform(-0.1, 0.1, N), x[N:] + rng.uniform(-0.2, 0.2, N),
                                  scale * rng.uniform(-3, 3, N)))
        actuation, generalized, commanded = _eval_idc(idc, x, desired)
        fl_actuation, fl_generalized, fl_commanded, fl_saturated = _eval_fl(fl, x, desired)
        assert np.max(np.abs(fl_actuation)) > 1.0
        np.testing.assert_allclose(actuation, fl_actuation, rtol=0, atol=1e-9)
        np.testing.assert_allclose(generalized, fl_generalized, rtol=0, atol=1e-9)
        np.testing.assert_allclose(commanded, fl_commanded, rtol=0, atol=1e-9)
        saturated.append(fl_saturated)
    assert saturated == [0.0, 0.0, 1.0]  # both branches of the saturation exercised


@pytest.mark.parametrize("with_pid_integrator", VARIANTS)
def test_damping_and_actuator_order_as_our_fl_controller(with_pid_integrator):
    plant = two_link_plant(DAMPED_TWO_LINK)
    assert not np.array_equal(plant.MakeActuationMatrix(), np.eye(2))  # actuator order ≠ joint order
    context = plant.CreateDefaultContext()
    idc = make_drake_idc(plant, context, FLGains(kp=50.0, kd=(9.0, 11.0)), with_pid_integrator=with_pid_integrator)
    fl = FeedbackLinearizationLaw(plant, context, FLGains(kp=50.0, kd=(9.0, 11.0)))
    x, desired = np.array([0.3, -0.5, 2.0, -3.0]), np.array([0.2, -0.4, 1.0, -1.0, 0.5, 0.7])
    actuation, generalized, _ = _eval_idc(idc, x, desired)
    fl_actuation, fl_generalized, _, _ = _eval_fl(fl, x, desired)
    np.testing.assert_allclose(actuation, fl_actuation, rtol=0, atol=1e-12)
    np.testing.assert_allclose(generalized, fl_generalized, rtol=0, atol=1e-12)
    no_damping = plant.CreateDefaultContext()
    for name in ("j1", "j2"):
        plant.GetJointByName(name).SetDampingVector(no_damping, [0.0])
    undamped, _, _ = _eval_idc(make_drake_idc(plant, no_damping, FLGains(kp=50.0, kd=(9.0, 11.0)),
                                              with_pid_integrator=with_pid_integrator), x, desired)
    # The damping torque D q̇ = (0.4·2, 0.15·(−3)) in joint order, mapped to actuator order (a2, a1).
    np.testing.assert_allclose(actuation - undamped, [0.15 * -3.0, 0.4 * 2.0], rtol=0, atol=1e-12)


def test_perturbed_nominal_parameters_are_used():
    plant, context = _nominal()
    x = np.concatenate((np.full(N, 0.3), np.zeros(N)))
    desired = np.concatenate((np.full(N, 0.3), np.zeros(2 * N)))
    plant.SetPositions(context, x[:N])
    gravity_nominal = -plant.CalcGravityGeneralizedForces(context)
    default = plant.CreateDefaultContext()
    plant.SetPositions(default, x[:N])
    gravity_true = -plant.CalcGravityGeneralizedForces(default)
    assert np.max(np.abs(gravity_nominal - gravity_true)) > 0.5
    for variant in VARIANTS:
        actuation, _, _ = _eval_idc(make_drake_idc(plant, context, with_pid_integrator=variant), x, desired)
        np.testing.assert_allclose(actuation, gravity_nominal, rtol=0, atol=1e-9)  # at rest on target: τ = ĝ(q)


@pytest.mark.parametrize("with_pid_integrator", VARIANTS)
def test_contains_only_drake_cpp_systems_and_named_ports(with_pid_integrator):
    plant, context = _nominal()
    idc = make_drake_idc(plant, context, with_pid_integrator=with_pid_integrator)
    leaves = list(_leaf_systems(idc))
    assert len(leaves) >= 4
    for leaf in leaves:
        assert type(leaf).__module__.startswith("pydrake."), f"{leaf.get_name()} is {type(leaf)}"
    assert idc.GetInputPort("estimated_state").size() == 2 * N
    assert idc.GetInputPort("desired_state").size() == 3 * N
    assert idc.GetOutputPort("actuation").size() == N
    assert idc.GetOutputPort("generalized_force").size() == N
    assert idc.GetOutputPort("commanded_acceleration").size() == N
    assert idc.num_input_ports() == 2
    assert idc.num_continuous_states() == (N if with_pid_integrator else 0)
    assert idc.num_discrete_state_groups() == 0


def _closed_loop(controller_kind: str, duration: float = 1.0):
    tc = 1e-3
    config = SinusoidalTrajectoryConfig.iiwa_default()
    builder = DiagramBuilder()
    plant = builder.AddSystem(iiwa_plant(tc))
    nominal = iiwa_plant()
    nominal_context = nominal.CreateDefaultContext()  # the true model
    trajectory = builder.AddSystem(SinusoidalTrajectory(config))
    if controller_kind == "fl":
        controller = builder.AddSystem(FeedbackLinearizationLaw(nominal, nominal_context))
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(N)))
        builder.Connect(zero.get_output_port(), controller.get_correction_input_port())
    else:
        controller = builder.AddSystem(make_drake_idc(nominal, nominal_context,
                                                      with_pid_integrator=controller_kind == "idc"))
    builder.Connect(plant.get_state_output_port(), controller.GetInputPort("estimated_state"))
    builder.Connect(trajectory.get_desired_state_output_port(), controller.GetInputPort("desired_state"))
    builder.Connect(controller.GetOutputPort("actuation"), plant.get_actuation_input_port())
    state_log = LogVectorOutput(plant.get_state_output_port(), builder, tc)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    q0, v0, _ = config.evaluate(0.0)
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(root), np.concatenate((q0, v0)))
    simulator.AdvanceTo(duration)
    log = state_log.FindLog(root)
    q_desired = config.evaluate(log.sample_times())[0]
    return log.data().T, q_desired


def test_closed_loop_on_the_true_model_tracks_like_our_fl():
    x_fl, q_desired = _closed_loop("fl")
    error = np.max(np.abs(x_fl[:, :N] - q_desired))
    assert error < 2e-3  # oracle FL: only the discretisation of a continuous reference is left
    for kind in ("idc", "stateless"):
        x, _ = _closed_loop(kind)
        np.testing.assert_allclose(x, x_fl, rtol=0, atol=1e-9)


def test_bad_inputs():
    plant, context = _nominal()
    unfinalized = MultibodyPlant(0.0)
    add_iiwa7(unfinalized)
    with pytest.raises(ValueError, match="plant: expected a finalized MultibodyPlant"):
        make_drake_idc(unfinalized)
    pendubot = pendubot_plant()
    with pytest.raises(ValueError, match="plant: expected a fully actuated plant"):
        make_drake_idc(pendubot)
    with pytest.raises(ValueError, match="nominal_context: expected a Context of nominal_plant"):
        make_drake_idc(plant, pendubot.CreateDefaultContext())
    with pytest.raises(ValueError, match="nominal_context: expected a Context of nominal_plant"):
        make_drake_idc(plant, "context")
    with pytest.raises(ValueError, match=r"make_drake_idc.gains: expected a FLGains"):
        make_drake_idc(plant, context, gains={"kp": 100.0})
    with pytest.raises(ValueError, match=r"FLGains.kp: expected 7 values"):
        make_drake_idc(plant, context, gains=FLGains(kp=(1.0, 2.0)))
    with pytest.raises(ValueError, match=r"make_drake_idc.saturate: expected a bool"):
        make_drake_idc(plant, context, saturate="yes")
    with pytest.raises(ValueError, match=r"make_drake_idc.with_pid_integrator: expected a bool"):
        make_drake_idc(plant, context, with_pid_integrator=1)
