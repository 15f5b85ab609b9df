"""Tests of fl_drake.world.joint_friction: the friction law, its effect on a discrete plant, bad inputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.world.joint_friction import FrictionParameters, JointFriction


def test_friction_law_one_system():
    params = FrictionParameters(viscous=(0.2, 0.0, 1.5), coulomb=(0.3, 0.7, 0.0), smoothing_velocity=0.05)
    friction = JointFriction(3, params)
    context = friction.CreateDefaultContext()
    assert friction.HasDirectFeedthrough(
        friction.get_plant_state_input_port().get_index(), friction.get_generalized_force_output_port().get_index()
    )
    rng = np.random.default_rng(2)
    for _ in range(5):
        q, v = rng.uniform(-2, 2, 3), rng.uniform(-1, 1, 3)
        friction.get_plant_state_input_port().FixValue(context, np.concatenate([q, v]))
        force = friction.get_generalized_force_output_port().Eval(context)
        expected = [
            -(b * vi + fc * (2.0 / math.pi) * math.atan(vi / 0.05))
            for b, fc, vi in zip((0.2, 0.0, 1.5), (0.3, 0.7, 0.0), v, strict=True)
        ]
        np.testing.assert_allclose(force, expected, rtol=1e-14, atol=1e-15)
        np.testing.assert_allclose(params.generalized_force(v), expected, rtol=1e-14, atol=1e-15)
    # Dissipative: never pushes in the direction of motion; tends to ±f_c away from zero velocity.
    friction.get_plant_state_input_port().FixValue(context, np.concatenate([np.zeros(3), [1e9, -1e9, 0.0]]))
    np.testing.assert_allclose(friction.get_generalized_force_output_port().Eval(context), [-0.2e9 - 0.3, 0.7, 0.0],
                               rtol=1e-9)  # the tail 1 − s(x) ≈ 2/(π x) = 3e-11 here


def test_signed_coefficients_zero_at_rest_and_odd():
    """Negative b and signed f_c (allow_negative): 0 at q̇ = 0; at ±q̇ the force is ∓(b q̇ + f_c s(q̇/v_s))."""
    b, f_c, v_s = (-0.1, 0.05, 0.0), (0.2, -0.2, -0.15), 0.01
    params = FrictionParameters(viscous=b, coulomb=f_c, smoothing_velocity=v_s, allow_negative=True)
    friction = JointFriction(3, params)
    context = friction.CreateDefaultContext()
    port = friction.get_generalized_force_output_port()
    friction.get_plant_state_input_port().FixValue(context, np.concatenate([[0.3, -1.0, 2.0], np.zeros(3)]))
    np.testing.assert_array_equal(port.Eval(context), np.zeros(3))
    def smooth(x):
        return (2.0 / math.pi) * math.atan(x)

    for qdot in (0.004, 0.5, 3.0):
        for sign in (1.0, -1.0):
            v = sign * qdot * np.ones(3)
            friction.get_plant_state_input_port().FixValue(context, np.concatenate([np.zeros(3), v]))
            expected = [-(bj * vj + fj * smooth(vj / v_s)) for bj, fj, vj in zip(b, f_c, v, strict=True)]
            np.testing.assert_allclose(port.Eval(context), expected, rtol=1e-14, atol=1e-16)
    # Joint 0 (b < 0, f_c > 0): Coulomb dominates at low speed (opposes motion), negative damping wins at high speed.
    friction.get_plant_state_input_port().FixValue(context, np.concatenate([np.zeros(3), [0.5, 0.0, 0.0]]))
    assert port.Eval(context)[0] < 0.0
    friction.get_plant_state_input_port().FixValue(context, np.concatenate([np.zeros(3), [5.0, 0.0, 0.0]]))
    assert port.Eval(context)[0] > 0.0
    # The Coulomb term tends to f_c at speed (the level), as 1 − 2/(π x).
    level = params.generalized_force(np.array([0.0, 1e6, 0.0]))[1] + 0.05 * 1e6
    assert level == pytest.approx(0.2, rel=1e-6)


def test_iiwa_default_values():
    params = FrictionParameters.iiwa_default()
    assert params.num_velocities == 7
    assert params.viscous[1] == pytest.approx(0.37328) and params.coulomb[0] == pytest.approx(0.31909)
    assert all(0.0 < b < 1.0 for b in params.viscous) and all(0.0 < f < 1.0 for f in params.coulomb)
    assert JointFriction(7, params).get_plant_state_input_port().size() == 14
    assert params.smoothing_velocity == 0.01 and not params.allow_negative
    pendubot = FrictionParameters.of_pendubot(PendubotParameters(b1=0.01, b2=0.02))
    assert pendubot.viscous == (0.01, 0.02) and pendubot.coulomb == (0.0, 0.0)


def test_friction_acts_on_a_discrete_plant_as_an_applied_force():
    """One step of the pendubot with and without friction: Δv differs by Tc (M + Tc D)⁻¹ τ_f(v_k)."""
    period = 1e-3
    pendubot = PendubotParameters(b1=0.02, b2=0.03)
    params = FrictionParameters(viscous=(0.4, 0.1), coulomb=(0.2, 0.3), smoothing_velocity=0.1)
    v0 = np.array([0.6, -0.3])
    velocities = []
    for with_friction in (False, True):
        builder = DiagramBuilder()
        plant = builder.AddSystem(MultibodyPlant(period))
        add_pendubot(plant, pendubot)
        plant.Finalize()
        torque = builder.AddSystem(ConstantVectorSource([0.5]))
        builder.Connect(torque.get_output_port(), plant.get_actuation_input_port())
        if with_friction:
            friction = builder.AddSystem(JointFriction(2, params))
            builder.Connect(plant.get_state_output_port(), friction.get_plant_state_input_port())
            builder.Connect(
                friction.get_generalized_force_output_port(), plant.get_applied_generalized_force_input_port()
            )
        simulator = Simulator(builder.Build())
        plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
        plant.SetPositions(plant_context, [0.4, 0.2])
        plant.SetVelocities(plant_context, v0)
        simulator.AdvanceTo(period)
        velocities.append(plant.GetVelocities(plant_context))
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, [0.4, 0.2])
    mass = plant.CalcMassMatrix(context)
    damping = np.diag([pendubot.b1, pendubot.b2])
    expected = period * np.linalg.solve(mass + period * damping, params.generalized_force(v0))
    np.testing.assert_allclose(velocities[1] - velocities[0], expected, rtol=1e-9, atol=1e-13)
    assert np.all(np.abs(expected) > 1e-5)


def test_bad_friction_parameters():
    with pytest.raises(ValueError, match=r"FrictionParameters\.viscous"):
        FrictionParameters(viscous=(float("inf"), 0.2), coulomb=(0.1, 0.1))
    with pytest.raises(ValueError, match=r"FrictionParameters\.coulomb"):
        FrictionParameters(viscous=(0.1, 0.2), coulomb=(0.1, None))
    with pytest.raises(ValueError, match=r"FrictionParameters\.viscous: expected .* >= 0"):
        FrictionParameters(viscous=(-0.1,), coulomb=(0.1,))
    with pytest.raises(TypeError):
        FrictionParameters(viscous=(0.1,), coulomb=(0.1,), profile="tanh")  # one law: no profile any more
    with pytest.raises(ValueError, match="coulomb"):
        FrictionParameters(viscous=(0.1, 0.2), coulomb=(0.1,))
    with pytest.raises(ValueError, match="viscous"):
        FrictionParameters(viscous=(), coulomb=())
    with pytest.raises(ValueError, match="viscous"):
        FrictionParameters(viscous=(float("nan"),), coulomb=(0.1,))
    with pytest.raises(ValueError, match="viscous"):
        FrictionParameters(viscous="abc", coulomb=(0.1,))
    with pytest.raises(ValueError, match="smoothing_velocity"):
        FrictionParameters(viscous=(0.1,), coulomb=(0.1,), smoothing_velocity=0.0)
    params = FrictionParameters(viscous=(0.1, 0.2), coulomb=(0.1, 0.1))
    with pytest.raises(ValueError, match="params: expected 3 coefficients"):
        JointFriction(3, params)
    with pytest.raises(ValueError, match="num_positions"):
        JointFriction(-1, params)
    with pytest.raises(ValueError, match="num_velocities"):
        JointFriction(2, params, num_velocities=0)
    with pytest.raises(ValueError, match="params"):
        JointFriction(2, {"viscous": (0.1, 0.2)})
