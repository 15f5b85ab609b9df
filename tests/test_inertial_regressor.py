"""InertialRegressor: Y θ against Drake's inverse dynamics, M, Christoffel C (skew Ṁ − 2C), URDF numbers, bad inputs."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import iiwa_plant, pendubot_plant, regressor_by_parameter_steps
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JointActuatorIndex, MultibodyForces, SpatialInertia, UnitInertia

from fl_drake.inertial_regressor import InertialRegressor
from fl_drake.models import add_iiwa7
from fl_drake.perturbation import perturb_inertial_parameters

N = 7
# Published numbers of the model file (models/iiwa7/iiwa7.urdf): link masses [kg], link 1 COM [m], central inertia.
URDF_MASSES = (2.7025, 2.7258, 3.175, 2.73, 1.69, 1.8, 0.4)
LINK1_COM = np.array([0.0, -0.0347, 0.113])
LINK1_CENTRAL = np.diag([0.0171, 0.0163, 0.006])


@pytest.fixture(scope="module")
def iiwa():
    plant = iiwa_plant()
    return plant, InertialRegressor(plant)


def _inverse_dynamics(plant, context, q, v, vdot):
    """Drake's τ = M vdot + C v − τ_g (force elements included)."""
    plant.SetPositionsAndVelocities(context, np.concatenate((q, v)))
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, vdot, forces)


def _random_states(rng, count=20):
    for _ in range(count):
        yield rng.uniform(-2.0, 2.0, N), rng.uniform(-2.0, 2.0, N), rng.uniform(-5.0, 5.0, N)


def test_parameter_layout_and_theta_match_the_model_file(iiwa):
    plant, regressor = iiwa
    assert regressor.num_parameters == 70
    assert regressor.body_names == tuple(f"iiwa_link_{i}" for i in range(1, 8))  # link 0 welded, link ee massless
    assert regressor.parameter_names[:4] == ("iiwa_link_1.m", "iiwa_link_1.mx", "iiwa_link_1.my", "iiwa_link_1.mz")
    theta = regressor.theta(plant.CreateDefaultContext())
    np.testing.assert_allclose(theta[::10], URDF_MASSES, rtol=0, atol=1e-12)
    np.testing.assert_allclose(theta[1:4], URDF_MASSES[0] * LINK1_COM, rtol=0, atol=1e-12)
    # Parallel-axis theorem: I_Bo = I_cm + m (|p|² 1 − p pᵀ).
    about_origin = LINK1_CENTRAL + URDF_MASSES[0] * (LINK1_COM @ LINK1_COM * np.eye(3) - np.outer(LINK1_COM, LINK1_COM))
    expected = [about_origin[0, 0], about_origin[1, 1], about_origin[2, 2], about_origin[0, 1], about_origin[0, 2],
                about_origin[1, 2]]
    np.testing.assert_allclose(theta[4:10], expected, rtol=0, atol=1e-12)


def test_regressor_times_true_theta_is_drake_inverse_dynamics(iiwa):
    plant, regressor = iiwa
    context = plant.CreateDefaultContext()
    theta = regressor.theta(context)
    for q, v, vdot in _random_states(np.random.default_rng(0)):
        Y = regressor.regressor(q, v, v, vdot)
        assert Y.shape == (N, 70)
        np.testing.assert_allclose(Y @ theta, _inverse_dynamics(plant, context, q, v, vdot), rtol=0, atol=1e-9)


def test_regressor_times_perturbed_theta_is_the_perturbed_inverse_dynamics(iiwa):
    plant, regressor = iiwa
    context = plant.CreateDefaultContext()
    theta_true = regressor.theta(context)
    perturb_inertial_parameters(plant, context, 0.2, 11)
    theta = regressor.theta(context)
    assert np.max(np.abs(theta - theta_true)) > 0.1  # the perturbation shows in θ
    for q, v, vdot in _random_states(np.random.default_rng(1)):
        np.testing.assert_allclose(regressor.regressor(q, v, v, vdot) @ theta,
                                   _inverse_dynamics(plant, context, q, v, vdot), rtol=0, atol=1e-9)


@pytest.mark.parametrize("gravity", ["tilted", "disabled"])
def test_the_plants_gravity_field_is_used(gravity):
    plant = MultibodyPlant(0.0)
    instance = add_iiwa7(plant)
    if gravity == "tilted":
        plant.mutable_gravity_field().set_gravity_vector([1.0, -2.0, -3.0])
    else:
        plant.mutable_gravity_field().set_enabled(instance, False)
    plant.Finalize()
    regressor = InertialRegressor(plant)
    context = plant.CreateDefaultContext()
    q, v, vdot = next(_random_states(np.random.default_rng(5), 1))
    np.testing.assert_allclose(regressor.regressor(q, v, v, vdot) @ regressor.theta(context),
                               _inverse_dynamics(plant, context, q, v, vdot), rtol=0, atol=1e-9)


def test_mass_matrix_gravity_and_bias_terms_separately(iiwa):
    plant, regressor = iiwa
    context = plant.CreateDefaultContext()
    theta = regressor.theta(context)
    rng = np.random.default_rng(2)
    q, v = rng.uniform(-2, 2, N), rng.uniform(-2, 2, N)
    plant.SetPositionsAndVelocities(context, np.concatenate((q, v)))
    zero = np.zeros(N)
    gravity = regressor.regressor(q, zero, zero, zero) @ theta
    np.testing.assert_allclose(gravity, -plant.CalcGravityGeneralizedForces(context), rtol=0, atol=1e-10)
    mass = plant.CalcMassMatrix(context)
    for i in range(N):
        column = regressor.regressor(q, zero, zero, np.eye(N)[i]) @ theta - gravity
        np.testing.assert_allclose(column, mass[:, i], rtol=0, atol=1e-12)
    bias = regressor.regressor(q, v, v, zero) @ theta - gravity
    np.testing.assert_allclose(bias, plant.CalcBiasTerm(context), rtol=0, atol=1e-10)


def test_every_column_matches_finite_parameter_changes_of_drake_dynamics(iiwa):
    """Y[:, k] = τ(θ + e_k) − τ(θ), exact by linearity; τ from double-precision Drake on changed spatial inertias."""
    plant, regressor = iiwa
    rng = np.random.default_rng(4)
    q, v, v_r, a_r = rng.uniform(-2, 2, N), rng.uniform(-2, 2, N), rng.uniform(-2, 2, N), rng.uniform(-5, 5, N)
    expected = regressor_by_parameter_steps(plant, regressor.body_names, q, v, v_r, a_r)
    assert np.count_nonzero(np.abs(expected) > 1e-6) > 200
    np.testing.assert_allclose(regressor.regressor(q, v, v_r, a_r), expected, rtol=0, atol=1e-11)


def test_coriolis_matrix_is_christoffel_symmetric_and_mdot_minus_2c_is_skew(iiwa):
    plant, regressor = iiwa
    context = plant.CreateDefaultContext()
    theta = regressor.theta(context)
    rng = np.random.default_rng(3)
    zero = np.zeros(N)
    for _ in range(3):
        q, v, w = rng.uniform(-2, 2, N), rng.uniform(-2, 2, N), rng.uniform(-2, 2, N)
        gravity = regressor.regressor(q, zero, zero, zero) @ theta
        # Christoffel symbols are symmetric: C(q, v) w = C(q, w) v.
        np.testing.assert_allclose(regressor.regressor(q, v, w, zero) @ theta - gravity,
                                   regressor.regressor(q, w, v, zero) @ theta - gravity, rtol=0, atol=1e-10)
        coriolis = np.column_stack([regressor.regressor(q, v, np.eye(N)[i], zero) @ theta - gravity
                                    for i in range(N)])
        h = 1e-5
        plant.SetPositions(context, q + h * v)
        mass_plus = plant.CalcMassMatrix(context)
        plant.SetPositions(context, q - h * v)
        mass_dot = (mass_plus - plant.CalcMassMatrix(context)) / (2 * h)
        skew = mass_dot - 2.0 * coriolis
        assert np.max(np.abs(skew)) > 1e-2  # not trivially zero
        np.testing.assert_allclose(skew + skew.T, 0.0, atol=1e-6)


def test_bad_inputs(iiwa):
    plant, regressor = iiwa
    good = np.zeros(N)
    for name, args in (("q", (np.zeros(6), good, good, good)), ("v", (good, [np.nan] * N, good, good)),
                       ("v_r", (good, good, "fast", good)), ("a_r", (good, good, good, np.zeros((N, 1))))):
        with pytest.raises(ValueError, match=f"^{name}: expected 7 finite numbers"):
            regressor.regressor(*args)
    with pytest.raises(ValueError, match="context: expected a Context of the plant"):
        regressor.theta("context")
    with pytest.raises(ValueError, match="context: expected a Context of the plant"):
        regressor.theta(_foreign_context())
    context = plant.CreateDefaultContext()
    ee = plant.GetBodyByName("iiwa_link_ee")
    ee.SetSpatialInertiaInBodyFrame(context, SpatialInertia(0.1, np.zeros(3), UnitInertia(1e-3, 1e-3, 1e-3)))
    with pytest.raises(ValueError, match="context: expected zero mass for 'iiwa_link_ee'"):
        regressor.theta(context)


def _foreign_context():
    return pendubot_plant().CreateDefaultContext()


def test_bad_plants():
    unfinalized = MultibodyPlant(0.0)
    add_iiwa7(unfinalized)
    with pytest.raises(ValueError, match="plant: expected a finalized MultibodyPlant"):
        InertialRegressor(unfinalized)
    pendubot = pendubot_plant()
    with pytest.raises(ValueError, match="plant: expected a fully actuated plant"):
        InertialRegressor(pendubot)
    rotor = MultibodyPlant(0.0)
    add_iiwa7(rotor)
    rotor.get_joint_actuator(JointActuatorIndex(0)).set_default_rotor_inertia(1e-4)
    rotor.get_joint_actuator(JointActuatorIndex(0)).set_default_gear_ratio(100.0)
    rotor.Finalize()
    with pytest.raises(ValueError, match="plant: expected actuators without reflected rotor inertia"):
        InertialRegressor(rotor)
    floating = MultibodyPlant(0.0)
    Parser(floating).AddModelsFromString(
        '<robot name="b"><link name="b"><inertial><mass value="1"/>'
        '<inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link></robot>', "urdf")
    floating.Finalize()
    with pytest.raises(ValueError, match="plant: expected nq == nv"):
        InertialRegressor(floating)
