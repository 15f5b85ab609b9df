"""Tests of fl_drake.diagrams.disturbances on minimal loops of both robots (discrete plant at 1 ms, constant command).

Every expected value is formed here from the logged true plant state, the noise sources' samples of the step and
the closed forms of the disturbances.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, VectorLogSink

from fl_drake.config.disturbances import Disturbances, TorquePulse
from fl_drake.diagrams.disturbances import (
    add_actuation_disturbances,
    add_generalized_force_disturbances,
    add_measurement_disturbances,
    add_velocity_noise,
)
from fl_drake.models import PendubotParameters, add_iiwa7, add_pendubot
from fl_drake.residual.finite_difference import FiniteDifferenceEstimator
from fl_drake.world.joint_encoder import JointEncoder
from fl_drake.world.joint_friction import FrictionParameters, JointFriction
from fl_drake.world.plant_disturbances import add_rotor_actuators, apply_rotor_inertia

TC = 1e-3
STEPS = 40
IIWA_Q0 = np.array([0.0, 0.6, 0.0, -1.0, 0.0, 0.5, 0.0])  # gravity moves the arm from here


@dataclass
class _Loop:
    diagram: Diagram
    plant: MultibodyPlant
    simulator: Simulator
    logs: dict[str, VectorLogSink]
    systems_added: int

    def data(self, name: str) -> np.ndarray:
        return self.logs[name].FindLog(self.simulator.get_context()).data().T

    def steps(self) -> np.ndarray:
        return np.rint(self.logs["state"].FindLog(self.simulator.get_context()).sample_times() / TC).astype(int)

    def noise(self, name: str, k: int) -> np.ndarray:
        return self.diagram.GetSubsystemByName(name).sample(int(k))


def _loop(robot: str, disturbances: Disturbances, command, *, extra_friction: FrictionParameters | None = None,
          params: PendubotParameters | None = None, q0=None, v0=None, torque_limits=None) -> _Loop:
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(TC))
    plant.set_name("plant")
    if robot == "pendubot":
        add_pendubot(plant, params or PendubotParameters())
    else:
        add_iiwa7(plant)
    add_rotor_actuators(plant, disturbances)
    plant.Finalize()
    apply_rotor_inertia(plant, disturbances)
    n = plant.num_positions()
    before = len(builder.GetSystems())
    encoder = builder.AddSystem(JointEncoder(n, period_s=TC))
    estimator = builder.AddSystem(FiniteDifferenceEstimator(n, period_s=TC))
    source = builder.AddSystem(ConstantVectorSource(np.asarray(command, dtype=float)))
    extra = None
    if extra_friction is not None:
        friction = builder.AddSystem(JointFriction(n, extra_friction))
        builder.Connect(plant.get_state_output_port(), friction.get_plant_state_input_port())
        extra = friction.get_generalized_force_output_port()
    own = len(builder.GetSystems()) - before
    builder.Connect(plant.get_state_output_port(), encoder.get_plant_state_input_port())
    measured = add_measurement_disturbances(builder, encoder.get_measured_position_output_port(), disturbances, TC)
    builder.Connect(measured, estimator.get_measured_position_input_port())
    estimate = add_velocity_noise(builder, estimator.get_estimated_state_output_port(), disturbances, TC)
    actuation = add_actuation_disturbances(builder, source.get_output_port(), plant, disturbances, TC, torque_limits)
    builder.Connect(actuation, plant.get_actuation_input_port())
    force = add_generalized_force_disturbances(builder, plant, disturbances, extra)
    if force is not None:
        builder.Connect(force, plant.get_applied_generalized_force_input_port())
    ports = {"state": plant.get_state_output_port(), "encoder": encoder.get_measured_position_output_port(),
             "measured": measured, "clean_estimate": estimator.get_estimated_state_output_port(),
             "estimate": estimate, "actuation": actuation}
    if force is not None:
        ports["force"] = force
    if extra is not None:
        ports["extra"] = extra
    logs = {name: LogVectorOutput(port, builder, TC) for name, port in ports.items()}
    added = len(builder.GetSystems()) - before - own - len(logs)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    if q0 is not None:
        plant.SetPositions(context, q0)
    if v0 is not None:
        plant.SetVelocities(context, v0)
    simulator.AdvanceTo((STEPS - 1) * TC)
    return _Loop(diagram, plant, simulator, logs, added)


@pytest.mark.parametrize("robot", ["pendubot", "iiwa"])
def test_no_disturbance_adds_nothing(robot):
    command = [0.3] if robot == "pendubot" else np.zeros(7)
    loop = _loop(robot, Disturbances(gear_ratio=6.0, coulomb_smoothing_velocity=0.05, seed=3), command)
    assert loop.systems_added == 0
    assert loop.plant.get_actuation_input_port().size() == len(command)
    np.testing.assert_array_equal(loop.data("measured"), loop.data("encoder"))
    np.testing.assert_array_equal(loop.data("estimate"), loop.data("clean_estimate"))
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(TC))
    add_pendubot(plant)
    plant.Finalize()
    assert add_generalized_force_disturbances(builder, plant, Disturbances()) is None
    extra = builder.AddSystem(ConstantVectorSource(np.zeros(2))).get_output_port()
    assert add_generalized_force_disturbances(builder, plant, Disturbances(), extra) is extra


def test_measurement_delay_is_exact_on_a_ramp():
    """Free rotation (no gravity, no damping): q is a ramp; the delayed measurement is q_{max(k−3, 0)} at every tick."""
    params = PendubotParameters(gravity=0.0, b1=0.0, b2=0.0)
    loop = _loop("pendubot", Disturbances(delay_s=0.003), [0.0], params=params, q0=[0.1, 0.0], v0=[2.0, 0.0])
    assert loop.systems_added == 1
    q = loop.data("state")[:, :2]
    assert np.all(np.diff(q[:, 0]) > 1e-3)  # a ramp
    k = loop.steps()
    expected = q[np.maximum(k - 3, 0)]
    np.testing.assert_array_equal(loop.data("measured"), expected)
    estimate = loop.data("estimate")
    np.testing.assert_array_equal(estimate[:, :2], expected)  # the estimator (unrestricted phase) reads it too
    np.testing.assert_allclose(estimate[5:, 2], 2.0, rtol=1e-9)  # delayed backward difference of the ramp
    np.testing.assert_array_equal(estimate[:4, 2], 0.0)  # the repeated first sample


def test_iiwa_delay_and_position_noise():
    d = Disturbances(delay_s=0.002, position_noise_std=tuple(np.linspace(1e-4, 7e-4, 7)), seed=9)
    loop = _loop("iiwa", d, np.zeros(7), q0=IIWA_Q0)
    assert loop.systems_added == 3
    q, k = loop.data("state")[:, :7], loop.steps()
    assert np.ptp(q[:, 1]) > 1e-4  # the arm moves under gravity
    expected = q[np.maximum(k - 2, 0)] + np.array([loop.noise("position_noise", i) for i in k])
    np.testing.assert_allclose(loop.data("measured"), expected, rtol=0, atol=1e-15)
    assert np.std(loop.data("measured") - q[np.maximum(k - 2, 0)]) > 1e-4


def test_velocity_noise_on_the_velocity_half_only():
    d = Disturbances(velocity_noise_std=(0.3, 0.5), seed=2)
    loop = _loop("pendubot", d, [0.5], q0=[0.4, -0.2])
    clean, noisy, k = loop.data("clean_estimate"), loop.data("estimate"), loop.steps()
    np.testing.assert_array_equal(noisy[:, :2], clean[:, :2])
    noise = np.array([loop.noise("velocity_noise", i) for i in k])
    np.testing.assert_array_equal(noise[:, :2], 0.0)
    np.testing.assert_allclose(noisy[:, 2:], clean[:, 2:] + noise[:, 2:], rtol=0, atol=1e-14)
    assert np.all(np.std(noise[:, 2:], axis=0) > 0.1)


def test_torque_noise_only_applied_torque_is_command_plus_the_sample():
    command = np.linspace(-2.0, 2.0, 7)
    d = Disturbances(torque_noise_std=0.4, seed=5)
    loop = _loop("iiwa", d, command)
    assert loop.systems_added == 2
    k = loop.steps()
    expected = command + np.array([loop.noise("torque_noise", i) for i in k])
    np.testing.assert_allclose(loop.data("actuation"), expected, rtol=0, atol=1e-15)
    plant_context = loop.plant.GetMyContextFromRoot(loop.simulator.get_context())
    np.testing.assert_allclose(loop.plant.get_actuation_input_port().Eval(plant_context), expected[-1], atol=1e-15)


def test_the_plant_applies_the_logged_motor_torque_over_the_step():
    """v_{k+1} − v_k = Tc M(q_k)⁻¹ (B τ_k + τ_g(q_k) − C(q_k, v_k) v_k) with τ_k the logged motor torque of tick k."""
    params = PendubotParameters(b1=0.0, b2=0.0)
    d = Disturbances(torque_response=1.5, torque_noise_std=0.3, rotor_inertia=2e-4, gear_ratio=6.0, seed=8)
    loop = _loop("pendubot", d, [0.9], params=params, q0=[0.3, -0.4])
    state, torque = loop.data("state"), loop.data("actuation")
    model = MultibodyPlant(0.0)
    add_pendubot(model, params)
    model.Finalize()
    context = model.CreateDefaultContext()
    for k in range(0, STEPS - 1, 7):
        model.SetPositionsAndVelocities(context, state[k])
        mass = model.CalcMassMatrix(context) + np.diag([0.0072, 0.0072])
        force = [torque[k, 0], 0.0] + model.CalcGravityGeneralizedForces(context) - model.CalcBiasTerm(context)
        np.testing.assert_allclose(state[k + 1, 2:] - state[k, 2:], TC * np.linalg.solve(mass, force), rtol=1e-8,
                                   atol=1e-12)
    assert np.all(torque[:, 1] == 0.0)


def test_pendubot_torque_response_with_rotor_padding():
    """k_r = 0.5, step U: τ_k = U (1 − 0.5^{k+1}) on the shoulder; the elbow's rotor actuator gets 0."""
    d = Disturbances(torque_response=0.5, rotor_inertia=1e-4, gear_ratio=6.0)
    loop = _loop("pendubot", d, [1.2])
    assert loop.plant.get_actuation_input_port().size() == 2 and loop.systems_added == 2
    k = loop.steps()
    expected = np.column_stack([1.2 * (1.0 - 0.5 ** (k + 1)), np.zeros(k.size)])
    np.testing.assert_allclose(loop.data("actuation"), expected, rtol=1e-13, atol=1e-15)
    # DFKI's clip after the noise: by default at the plant's effort limit (3.5 N·m here), or at the given one.
    noise = Disturbances(torque_noise_std=2.0, seed=1)
    assert np.max(np.abs(_loop("pendubot", noise, [3.0]).data("actuation"))) == 3.5
    limited = _loop("pendubot", noise, [3.0], torque_limits=4.0)
    assert np.max(np.abs(limited.data("actuation"))) == 4.0
    k = limited.steps()
    raw = 3.0 + np.array([limited.noise("torque_noise", i)[0] for i in k])
    np.testing.assert_allclose(limited.data("actuation")[:, 0], np.clip(raw, -4.0, 4.0), rtol=1e-15)
    unlimited = _loop("pendubot", noise, [3.0], torque_limits=math.inf)
    assert unlimited.systems_added == 2 and np.max(unlimited.data("actuation")) > 4.0
    np.testing.assert_allclose(unlimited.data("actuation")[:, 0], raw, rtol=1e-15)


def test_generalized_force_stage_friction_pulses_and_extra():
    b, f_c = (-0.05, 0.1), (0.2, -0.1)
    pulses = (TorquePulse(0, 0.01, 0.005, 3.0), TorquePulse(1, 0.02, 0.004, -2.0))
    d = Disturbances(damping=b, coulomb_friction=f_c, pulses=pulses)
    stated = FrictionParameters(viscous=(0.01, 0.02), coulomb=(0.03, 0.04))
    loop = _loop("pendubot", d, [0.8], extra_friction=stated, q0=[0.5, 1.0], v0=[-0.5, 0.2])
    assert loop.systems_added == 3
    state, k = loop.data("state"), loop.steps()
    velocity, t = state[:, 2:], k * TC
    def s(x):  # the one law's smooth sign, for both the disturbance and the stated friction
        return (2.0 / np.pi) * np.arctan(x)

    friction = -(np.array(b) * velocity + np.array(f_c) * s(velocity / 0.01))
    bumps = np.column_stack([3.0 * np.exp(-((t - 0.01) ** 2) / (2 * 0.005**2)),
                             -2.0 * np.exp(-((t - 0.02) ** 2) / (2 * 0.004**2))])
    extra = -(np.array(stated.viscous) * velocity + np.array(stated.coulomb) * s(velocity / 0.01))
    np.testing.assert_allclose(loop.data("force"), friction + bumps + extra, rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(loop.data("extra"), extra, rtol=1e-12, atol=1e-15)
    assert np.max(np.abs(bumps[:, 1])) > 1.5  # the elbow pulse is in the record
    plant_context = loop.plant.GetMyContextFromRoot(loop.simulator.get_context())
    force_now = loop.plant.get_applied_generalized_force_input_port().Eval(plant_context)
    v_now = loop.plant.GetVelocities(plant_context)
    t_now = loop.simulator.get_context().get_time()
    expected_now = (-(np.array(b) * v_now + np.array(f_c) * s(v_now / 0.01))
                    - (np.array(stated.viscous) * v_now + np.array(stated.coulomb) * s(v_now / 0.01))
                    + [3.0 * math.exp(-((t_now - 0.01) ** 2) / (2 * 0.005**2)),
                       -2.0 * math.exp(-((t_now - 0.02) ** 2) / (2 * 0.004**2))])
    np.testing.assert_allclose(force_now, expected_now, rtol=1e-12, atol=1e-14)


def test_iiwa_stated_friction_plus_damping():
    d = Disturbances(damping=0.2)
    loop = _loop("iiwa", d, np.zeros(7), extra_friction=FrictionParameters.iiwa_default(), q0=IIWA_Q0)
    velocity = loop.data("state")[:, 7:]
    np.testing.assert_allclose(loop.data("force"), loop.data("extra") - 0.2 * velocity, rtol=1e-12, atol=1e-14)
    assert np.max(np.abs(velocity)) > 1e-3


def test_wiring_bad_inputs():
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(TC))
    add_pendubot(plant)
    plant.Finalize()
    encoder = builder.AddSystem(JointEncoder(2, period_s=TC))
    port = encoder.get_measured_position_output_port()
    with pytest.raises(ValueError, match=r"Disturbances\.delay_s: expected a whole number of control periods"):
        add_measurement_disturbances(builder, port, Disturbances(delay_s=0.0025), TC)
    with pytest.raises(ValueError, match=r"Disturbances\.position_noise_std: expected a scalar or 2 values"):
        add_measurement_disturbances(builder, port, Disturbances(position_noise_std=(0.1, 0.1, 0.1)), TC)
    with pytest.raises(ValueError, match="estimated_state: expected an output port of size 2n"):
        add_velocity_noise(builder, builder.AddSystem(ConstantVectorSource(np.zeros(3))).get_output_port(),
                           Disturbances(velocity_noise_std=0.1), TC)
    command = builder.AddSystem(ConstantVectorSource(np.zeros(2))).get_output_port()
    with pytest.raises(ValueError, match="commanded_torque: expected the size of the plant's model actuators"):
        add_actuation_disturbances(builder, command, plant, Disturbances(torque_noise_std=0.1), TC)
    with pytest.raises(ValueError, match=r"Disturbances\.torque_response: expected a scalar or 1 values"):
        add_actuation_disturbances(builder, builder.AddSystem(ConstantVectorSource([0.0])).get_output_port(), plant,
                                   Disturbances(torque_response=(0.5, 0.5)), TC)
    with pytest.raises(ValueError, match="extra"):
        add_generalized_force_disturbances(builder, plant, Disturbances(damping=0.1), command.get_system())
    with pytest.raises(ValueError, match="builder"):
        add_measurement_disturbances(None, port, Disturbances(), TC)
    with pytest.raises(ValueError, match="disturbances"):
        add_velocity_noise(builder, port, {"velocity_noise_std": 0.1}, TC)
    with pytest.raises(ValueError, match="period_s"):
        add_measurement_disturbances(builder, port, Disturbances(), 0.0)
    unfinalized = MultibodyPlant(TC)
    with pytest.raises(ValueError, match="plant"):
        add_generalized_force_disturbances(builder, unfinalized, Disturbances())
