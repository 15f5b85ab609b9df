"""Tests of fl_drake.world.plant_disturbances: reflected rotor inertia, DFKI Pendubot scaling, body scaling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource

from fl_drake.config.disturbances import Disturbances
from fl_drake.models import PendubotParameters, add_iiwa7, add_pendubot
from fl_drake.world.plant_disturbances import (
    ROTOR_ACTUATOR_SUFFIX,
    add_rotor_actuators,
    apply_body_scaling,
    apply_rotor_inertia,
    scaled_pendubot_parameters,
)

RNG = np.random.default_rng(4)


def _plant(add, disturbances=None, time_step=0.0, params=None):
    plant = MultibodyPlant(time_step)
    add(plant) if params is None else add(plant, params)
    if disturbances is not None:
        add_rotor_actuators(plant, disturbances)
    plant.Finalize()
    if disturbances is not None:
        apply_rotor_inertia(plant, disturbances)
    return plant


def _mass_matrix(plant, q):
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, q)
    return plant.CalcMassMatrix(context)


def test_pendubot_rotor_inertia_adds_diag_and_a_zero_input_elbow_actuator():
    d = Disturbances(rotor_inertia=(1e-4, 5e-5), gear_ratio=(6.0, 4.0))
    plain, true = _plant(add_pendubot), _plant(add_pendubot, d)
    assert true.num_actuated_dofs() == 2 and true.get_actuation_input_port().size() == 2
    names = [true.get_joint_actuator(a).name() for a in true.GetJointActuatorIndices()]
    assert names == ["shoulder_motor", "elbow" + ROTOR_ACTUATOR_SUFFIX]
    for _ in range(4):
        q = RNG.uniform(-math.pi, math.pi, 2)
        np.testing.assert_allclose(_mass_matrix(true, q), _mass_matrix(plain, q) + np.diag([36e-4, 16 * 5e-5]),
                                   rtol=1e-14, atol=1e-16)
    unchanged = _plant(add_pendubot, Disturbances(gear_ratio=6.0))
    assert unchanged.num_actuated_dofs() == 1


def test_iiwa_rotor_inertia_on_every_joint_and_on_top_of_an_existing_one():
    rotor = tuple(RNG.uniform(1e-5, 1e-4, 7))
    d = Disturbances(rotor_inertia=rotor, gear_ratio=100.0)
    plain, true = _plant(add_iiwa7), _plant(add_iiwa7, d)
    assert true.num_actuated_dofs() == 7
    q = RNG.uniform(-1.0, 1.0, 7)
    np.testing.assert_allclose(_mass_matrix(true, q), _mass_matrix(plain, q) + np.diag(1e4 * np.array(rotor)),
                               rtol=1e-13, atol=1e-14)
    # An actuator that already reflects 2e-5·3² keeps it: M = M0 + diag(R0) + diag(gr² Ir).
    base = MultibodyPlant(0.0)
    add_pendubot(base)
    shoulder = base.get_joint_actuator(base.GetJointActuatorIndices()[0])
    shoulder.set_default_rotor_inertia(2e-5)
    shoulder.set_default_gear_ratio(3.0)
    add_rotor_actuators(base, Disturbances(rotor_inertia=1e-4, gear_ratio=6.0))
    base.Finalize()
    apply_rotor_inertia(base, Disturbances(rotor_inertia=1e-4, gear_ratio=6.0))
    q = np.array([0.4, -1.1])
    np.testing.assert_allclose(_mass_matrix(base, q), _mass_matrix(_plant(add_pendubot), q)
                               + np.diag([18e-5 + 36e-4, 36e-4]), rtol=1e-14)


def test_discrete_step_uses_the_reflected_inertia():
    """One 1-ms step from rest without gravity: v_1 = Tc M⁻¹ B τ with M including gr² Ir (elbow input held at 0)."""
    params = PendubotParameters(gravity=0.0, b1=0.0, b2=0.0)
    d = Disturbances(rotor_inertia=1e-3, gear_ratio=6.0)
    builder = DiagramBuilder()
    plant = builder.AddSystem(_plant(add_pendubot, d, time_step=1e-3, params=params))
    torque = builder.AddSystem(ConstantVectorSource([0.7, 0.0]))
    builder.Connect(torque.get_output_port(), plant.get_actuation_input_port())
    simulator = Simulator(builder.Build())
    context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(context, [0.3, 0.5])
    simulator.AdvanceTo(1e-3)
    mass = _mass_matrix(_plant(add_pendubot, params=params), [0.3, 0.5]) + np.diag([0.036, 0.036])
    expected = 1e-3 * np.linalg.solve(mass, [0.7, 0.0])
    np.testing.assert_allclose(plant.GetVelocities(context), expected, rtol=1e-10)


def test_rotor_inertia_bad_inputs():
    plant = _plant(add_pendubot)
    with pytest.raises(ValueError, match="not finalized"):
        add_rotor_actuators(plant, Disturbances(rotor_inertia=1e-4))
    with pytest.raises(ValueError, match="actuator on joint 'elbow'"):
        apply_rotor_inertia(plant, Disturbances(rotor_inertia=1e-4))
    with pytest.raises(ValueError, match=r"Disturbances\.rotor_inertia: expected a scalar or 2 values"):
        apply_rotor_inertia(plant, Disturbances(rotor_inertia=(1e-4, 1e-4, 1e-4)))
    with pytest.raises(ValueError, match="disturbances"):
        apply_rotor_inertia(plant, {"rotor_inertia": 1e-4})


# --- Pendubot scaling (DFKI semantics) ---------------------------------------------------------------------------

def _dfki_closed_form(m1, m2, l1, r1, r2, i1, i2, g, q):
    """DFKI's M(q) and Drake's gravity generalized force from (m, l, r, I about the joint)."""
    c2 = math.cos(q[1])
    mass = np.array([[i1 + i2 + m2 * l1**2 + 2 * m2 * l1 * r2 * c2, i2 + m2 * l1 * r2 * c2],
                     [i2 + m2 * l1 * r2 * c2, i2]])
    s1, s12 = math.sin(q[0]), math.sin(q[0] + q[1])
    gravity = -g * np.array([(m1 * r1 + m2 * l1) * s1 + m2 * r2 * s12, m2 * r2 * s12])
    return mass, gravity


@pytest.mark.parametrize("base", ["default", "dfki_c0"])
@pytest.mark.parametrize("scaling", [{"m1r1": 1.25}, {"m1r1": 0.75}, {"I1": 0.8}, {"m2r2": 1.25}, {"m2r2": 0.75},
                                     {"m2": 1.25}, {"m2": 0.75}, {"I2": 0.75}, {"I2": 1.25},
                                     {"m1r1": 1.2, "I1": 0.9, "m2r2": 0.85, "m2": 1.1, "I2": 0.8}])
def test_scaled_pendubot_matches_the_dfki_closed_form(base, scaling):
    params = PendubotParameters() if base == "default" else PendubotParameters.dfki_c0()
    scaled = scaled_pendubot_parameters(params, scaling)
    f = {k: scaling.get(k, 1.0) for k in ("m1r1", "I1", "m2r2", "m2", "I2")}
    # DFKI's scaled parameters, from the unscaled ones (I about the joint = I_com + m lc²).
    m1, m2, l1 = params.m1, params.m2 * f["m2"], params.l1
    r1, r2 = params.lc1 * f["m1r1"], params.lc2 * f["m2r2"]
    i1 = (params.I1 + params.m1 * params.lc1**2) * f["I1"]
    i2 = (params.I2 + params.m2 * params.lc2**2) * f["I2"]
    plant = MultibodyPlant(0.0)
    add_pendubot(plant, scaled)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    for q in ([0.0, 0.0], [0.7, -1.9], [2.5, 0.4], [-math.pi / 2, math.pi]):
        plant.SetPositions(context, q)
        mass, gravity = _dfki_closed_form(m1, m2, l1, r1, r2, i1, i2, params.gravity, q)
        np.testing.assert_allclose(plant.CalcMassMatrix(context), mass, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(plant.CalcGravityGeneralizedForces(context), gravity, rtol=1e-10, atol=1e-13)
    assert scaled.torque_limit == params.torque_limit and scaled.b1 == params.b1


def test_pendubot_scaling_identity_and_bad_inputs():
    params = PendubotParameters.dfki_c0()
    assert scaled_pendubot_parameters(params, {}) is params
    with pytest.raises(ValueError, match="scaling: expected keys among"):
        scaled_pendubot_parameters(params, {"link2.mass": 1.1})
    with pytest.raises(ValueError, match="scaling"):
        scaled_pendubot_parameters(params, {"m2": -1.0})
    with pytest.raises(ValueError, match="physical Pendubot"):
        scaled_pendubot_parameters(params, {"I1": 0.3, "I2": 0.75})
    with pytest.raises(ValueError, match="params"):
        scaled_pendubot_parameters(params.as_dict(), {"m2": 1.1})


# --- body scaling of any plant -----------------------------------------------------------------------------------

def test_iiwa_link7_scaling_on_the_mass_matrix():
    """mass × s: ΔM = (s − 1) m J_vᵀ J_v (COM Jacobian); inertia × s: ΔM = (s − 1) J_ωᵀ I_c,W J_ω."""
    plant = _plant(add_iiwa7)
    q = RNG.uniform(-1.0, 1.0, 7)
    reference = plant.CreateDefaultContext()
    plant.SetPositions(reference, q)
    link = plant.GetBodyByName("iiwa_link_7")
    spatial = link.CalcSpatialInertiaInBodyFrame(reference)
    mass, com = spatial.get_mass(), spatial.get_com()
    frame, world = link.body_frame(), plant.world_frame()
    j_v = plant.CalcJacobianTranslationalVelocity(reference, JacobianWrtVariable.kV, frame, com, world, world)
    j_w = plant.CalcJacobianSpatialVelocity(reference, JacobianWrtVariable.kV, frame, com, world, world)[:3]
    rotation = plant.EvalBodyPoseInWorld(reference, link).rotation().matrix()
    central = spatial.Shift(com).CalcRotationalInertia().CopyToFullMatrix3()
    m0 = plant.CalcMassMatrix(reference)

    scaled = plant.CreateDefaultContext()
    plant.SetPositions(scaled, q)
    apply_body_scaling(plant, scaled, {"iiwa_link_7.mass": 1.3})
    np.testing.assert_allclose(plant.CalcMassMatrix(scaled), m0 + 0.3 * mass * j_v.T @ j_v, rtol=1e-12, atol=1e-14)
    assert link.get_mass(scaled) == pytest.approx(1.3 * mass)
    np.testing.assert_allclose(link.CalcCenterOfMassInBodyFrame(scaled), com, rtol=1e-14)

    inertia = plant.CreateDefaultContext()
    plant.SetPositions(inertia, q)
    apply_body_scaling(plant, inertia, {"iiwa_link_7.inertia": 0.8})
    expected = m0 - 0.2 * j_w.T @ rotation @ central @ rotation.T @ j_w
    np.testing.assert_allclose(plant.CalcMassMatrix(inertia), expected, rtol=1e-12, atol=1e-14)

    com_context = plant.CreateDefaultContext()
    apply_body_scaling(plant, com_context, {"iiwa_link_7.com": 1.5, "iiwa_link_6.mass": 0.9})
    np.testing.assert_allclose(link.CalcCenterOfMassInBodyFrame(com_context), 1.5 * com, rtol=1e-14)
    assert link.get_mass(com_context) == pytest.approx(mass)
    link6 = plant.GetBodyByName("iiwa_link_6")
    assert link6.get_mass(com_context) == pytest.approx(0.9 * link6.get_mass(reference))
    np.testing.assert_allclose(plant.CalcMassMatrix(reference), m0)  # other contexts untouched


def test_body_scaling_bad_inputs():
    plant = _plant(add_iiwa7)
    context = plant.CreateDefaultContext()
    with pytest.raises(ValueError, match="naming one body"):
        apply_body_scaling(plant, context, {"iiwa_link_9.mass": 1.1})
    with pytest.raises(ValueError, match="naming one body"):
        apply_body_scaling(plant, context, {"m2": 1.1})
    with pytest.raises(ValueError, match="scaling"):
        apply_body_scaling(plant, context, {"iiwa_link_7.mass": 0.0})
    with pytest.raises(ValueError, match="context"):
        apply_body_scaling(plant, None, {"iiwa_link_7.mass": 1.1})
