"""Model files: parsing, the Pendubot against its textbook equations, the iiwa 7 against the reference table."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant

from fl_drake.models import (
    IIWA7_END_EFFECTOR_FRAME,
    IIWA7_URDF,
    MODEL_PACKAGE_NAME,
    PACKAGE_XML,
    PENDUBOT_URDF,
    PendubotParameters,
    add_iiwa7,
    add_pendubot,
    pendubot_urdf,
    register_model_package,
    robot_summaries,
)


def _pendubot_plant(params: PendubotParameters | None = None) -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    add_pendubot(plant, params)
    plant.Finalize()
    return plant


def _textbook(p: PendubotParameters, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """M(q), C(q, v)v and the gravity generalized force of a Pendubot, q = 0 down, q2 relative (Spong form)."""
    c2, s2 = np.cos(q[1]), np.sin(q[1])
    h = p.m2 * p.l1 * p.lc2
    m11 = p.I1 + p.I2 + p.m1 * p.lc1**2 + p.m2 * (p.l1**2 + p.lc2**2) + 2 * h * c2
    m12 = p.I2 + p.m2 * p.lc2**2 + h * c2
    m22 = p.I2 + p.m2 * p.lc2**2
    mass = np.array([[m11, m12], [m12, m22]])
    coriolis = np.array([-h * s2 * (2 * v[0] * v[1] + v[1] ** 2), h * s2 * v[0] ** 2])
    g = p.gravity
    g12 = p.m2 * p.lc2 * g * np.sin(q[0] + q[1])
    gravity = -np.array([(p.m1 * p.lc1 + p.m2 * p.l1) * g * np.sin(q[0]) + g12, g12])
    return mass, coriolis, gravity


def test_every_model_file_parses_with_a_scene_graph():
    from pydrake.multibody.plant import AddMultibodyPlantSceneGraph
    from pydrake.systems.framework import DiagramBuilder

    for path, base, dofs in ((IIWA7_URDF, "iiwa_link_0", 7), (PENDUBOT_URDF, "base", 2)):
        builder = DiagramBuilder()
        plant, _ = AddMultibodyPlantSceneGraph(builder, 1e-3)
        Parser(plant).AddModels(str(path))
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(base))
        plant.Finalize()
        assert plant.num_positions() == dofs
        builder.Build()
    assert "package://drake_models" not in IIWA7_URDF.read_text()


def test_models_resolve_as_package_urls():
    plant = MultibodyPlant(0.0)
    parser = Parser(plant)
    register_model_package(parser)
    register_model_package(parser)  # idempotent
    assert parser.package_map().GetPath(MODEL_PACKAGE_NAME) == str(PACKAGE_XML.parent)
    parser.AddModelsFromUrl(f"package://{MODEL_PACKAGE_NAME}/iiwa7/iiwa7.urdf")
    parser.AddModelsFromUrl(f"package://{MODEL_PACKAGE_NAME}/pendubot/pendubot.urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("iiwa_link_0"))
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base"))
    plant.Finalize()
    assert plant.num_positions() == 9 and plant.num_actuators() == 8


def test_shipped_pendubot_file_equals_the_generator_defaults():
    assert PENDUBOT_URDF.read_text() == pendubot_urdf(PendubotParameters())


@pytest.mark.parametrize("seed", range(5))
def test_pendubot_dynamics_equal_textbook_equations(seed):
    rng = np.random.default_rng(seed)
    if seed == 0:
        params = PendubotParameters()
    else:
        l1, l2 = rng.uniform(0.2, 1.5, size=2)
        params = PendubotParameters(
            m1=rng.uniform(0.1, 3), m2=rng.uniform(0.1, 3), l1=l1, l2=l2,
            lc1=rng.uniform(0.1, 1.0) * l1, lc2=rng.uniform(0.1, 1.0) * l2,
            I1=rng.uniform(1e-3, 0.2), I2=rng.uniform(1e-3, 0.2), b1=0.0, b2=0.0,
            torque_limit=rng.uniform(1, 10), gravity=rng.uniform(1, 12),
        )
    plant = _pendubot_plant(params)
    context = plant.CreateDefaultContext()
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, 2)
        v = rng.uniform(-5, 5, 2)
        plant.SetPositions(context, q)
        plant.SetVelocities(context, v)
        mass, coriolis, gravity = _textbook(params, q, v)
        np.testing.assert_allclose(plant.CalcMassMatrix(context), mass, rtol=0, atol=1e-12)
        np.testing.assert_allclose(plant.CalcBiasTerm(context), coriolis, rtol=0, atol=1e-12)
        np.testing.assert_allclose(plant.CalcGravityGeneralizedForces(context), gravity, rtol=0, atol=1e-12)


def test_pendubot_structure_damping_and_tip():
    params = PendubotParameters(b1=0.02, b2=0.03)
    plant = _pendubot_plant(params)
    assert plant.num_actuators() == 1
    assert plant.get_joint_actuator(plant.GetJointActuatorIndices()[0]).joint().name() == "shoulder"
    np.testing.assert_allclose(plant.MakeActuationMatrix(), [[1.0], [0.0]])
    assert plant.GetJointByName("shoulder").default_damping() == pytest.approx(0.02)
    assert plant.GetJointByName("elbow").default_damping() == pytest.approx(0.03)
    context = plant.CreateDefaultContext()
    plant.SetPositions(context, [np.pi, 0.0])
    tip = plant.GetFrameByName("tip").CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(tip, [0, 0, params.l1 + params.l2], atol=1e-12)
    assert plant.get_actuation_input_port().size() == 1


def test_iiwa7_structure_mass_and_limits():
    plant = MultibodyPlant(0.0)
    instance = add_iiwa7(plant)
    plant.Finalize()
    assert plant.num_positions() == plant.num_velocities() == plant.num_actuators() == 7
    context = plant.CreateDefaultContext()
    links = [plant.GetBodyByName(f"iiwa_link_{i}", instance) for i in range(1, 8)]
    assert sum(b.get_mass(context) for b in links) == pytest.approx(15.2233, abs=1e-9)
    np.testing.assert_allclose(plant.GetPositionUpperLimits(), [2.96706, 2.0944, 2.96706, 2.0944, 2.96706, 2.0944,
                                                                3.05433])
    np.testing.assert_allclose(plant.GetPositionLowerLimits(), -plant.GetPositionUpperLimits())
    np.testing.assert_allclose(
        plant.GetVelocityUpperLimits(),
        [1.7104226670, 1.7104226670, 1.7453292520, 2.2689280276, 2.4434609528, 3.1415926536, 3.1415926536],
    )
    efforts = [plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()]
    np.testing.assert_allclose(efforts, [176, 176, 110, 110, 110, 40, 40])
    for i, body in enumerate(links, start=1):
        assert plant.GetJointByName(f"iiwa_joint_{i}").type_name() == "revolute"
        assert body.name() == f"iiwa_link_{i}"
    plant.GetFrameByName(IIWA7_END_EFFECTOR_FRAME)
    # Kinematics at q = 0 (reference table 1.1): link origins on the z axis, flange at 1.22 + 0.045 m.
    z = [plant.GetBodyByName(f"iiwa_link_{i}").EvalPoseInWorld(context).translation()[2] for i in range(1, 8)]
    np.testing.assert_allclose(z, [0.1575, 0.3405, 0.5245, 0.74, 0.924, 1.1395, 1.22], atol=1e-12)
    ee = plant.GetFrameByName(IIWA7_END_EFFECTOR_FRAME).CalcPoseInWorld(context).translation()
    np.testing.assert_allclose(ee, [0, 0, 1.265], atol=1e-12)


def test_iiwa7_joint_axes_match_the_reference_and_joint1_carries_no_gravity():
    plant = MultibodyPlant(0.0)
    add_iiwa7(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    expected = [(0, 0, 1), (0, 1, 0), (0, 0, 1), (0, -1, 0), (0, 0, 1), (0, 1, 0), (0, 0, 1)]
    for i, axis in enumerate(expected, start=1):
        frame = plant.GetJointByName(f"iiwa_joint_{i}").frame_on_child()
        z_axis = frame.CalcPoseInWorld(context).rotation().matrix()[:, 2]
        np.testing.assert_allclose(z_axis, axis, atol=1e-12)
    rng = np.random.default_rng(0)
    upper = plant.GetPositionUpperLimits()
    for _ in range(200):
        plant.SetPositions(context, rng.uniform(-upper, upper))
        assert abs(plant.CalcGravityGeneralizedForces(context)[0]) < 1e-12


def test_robot_summaries():
    iiwa, pendubot = robot_summaries()
    assert iiwa.num_dofs == 7 and len(iiwa.actuated_joints) == 7 and iiwa.passive_joints == ()
    assert iiwa.moving_mass == pytest.approx(15.2233)
    assert pendubot.actuated_joints == ("shoulder",) and pendubot.passive_joints == ("elbow",)
    assert pendubot.torque_limits == (3.5,)


@pytest.mark.parametrize("field", ["m1", "m2", "l1", "l2", "lc1", "lc2", "torque_limit"])
@pytest.mark.parametrize("value", [0.0, -1.0, float("nan")])
def test_pendubot_parameters_reject_non_positive_values(field, value):
    with pytest.raises(ValueError, match=rf"PendubotParameters\.{field}: expected a finite value > 0, received"):
        dataclasses.replace(PendubotParameters(), **{field: value})


@pytest.mark.parametrize("field", ["I1", "I2"])
def test_pendubot_point_mass_links_are_allowed_negative_inertia_is_not(field):
    assert getattr(dataclasses.replace(PendubotParameters(), **{field: 0.0}), field) == 0.0
    with pytest.raises(ValueError, match=rf"PendubotParameters\.{field}: expected a finite value >= 0, received -1"):
        dataclasses.replace(PendubotParameters(), **{field: -1.0})


def test_dfki_c0_has_the_identified_planar_dynamics():
    # benchmarks.md section 2, design C.0 / model 3.0: m, l, r and inertias about the joints (I2_pivot < m2 r2²).
    m1, m2, l1, r1, r2, i1, i2, g = 0.64169, 0.56394, 0.2, 0.2, 0.32127, 0.026711, 0.053878, 9.81
    params = PendubotParameters.dfki_c0()
    assert params.torque_limit == 6.0 and params.l2 == 0.3 and params.I2 >= 0.0
    plant = MultibodyPlant(0.0)
    add_pendubot(plant, params)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    for q in ([0.3, 1.1], [-2.0, 0.4], [3.0, -2.5]):
        plant.SetPositions(context, q)
        c2 = np.cos(q[1])
        expected_m = [[i1 + i2 + m2 * l1**2 + 2 * m2 * l1 * r2 * c2, i2 + m2 * l1 * r2 * c2],
                      [i2 + m2 * l1 * r2 * c2, i2]]
        np.testing.assert_allclose(plant.CalcMassMatrix(context), expected_m, atol=1e-12)
        s1, s12 = np.sin(q[0]), np.sin(q[0] + q[1])
        expected_g = [(m1 * r1 + m2 * l1) * g * s1 + m2 * r2 * g * s12, m2 * r2 * g * s12]
        np.testing.assert_allclose(-plant.CalcGravityGeneralizedForces(context), expected_g, atol=1e-12)


def test_from_pivot_inertias_refuses_an_unphysical_pendubot():
    with pytest.raises(ValueError, match=r"PendubotParameters\.from_pivot_inertias: expected parameters of a physical"):
        PendubotParameters.from_pivot_inertias(m1=0.1, m2=1.0, l1=0.5, l2=0.5, r1=0.25, r2=0.5, I1_pivot=0.01,
                                               I2_pivot=0.01)


def test_pendubot_parameters_reject_negative_damping():
    with pytest.raises(ValueError, match=r"PendubotParameters\.b2: .*received -0\.1"):
        PendubotParameters(b2=-0.1)


def test_missing_model_path_is_a_value_error(tmp_path):
    missing = tmp_path / "nope.urdf"
    with pytest.raises(ValueError, match=r"model file: expected an existing URDF/SDF file, received .*nope\.urdf"):
        add_iiwa7(MultibodyPlant(0.0), path=missing)
    with pytest.raises(ValueError, match="params: expected PendubotParameters"):
        add_pendubot(MultibodyPlant(0.0), params={"m1": 1.0})
