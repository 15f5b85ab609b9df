"""build_tracking_diagram: wiring, timing alignment of the training pairs, user model files, bad configs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces_
from pydrake.systems.analysis import Simulator

from fl_drake.diagrams.tracking import LearnerOptions, TrackingDiagramConfig, build_tracking_diagram
from fl_drake.models import IIWA7_URDF, add_iiwa7
from fl_drake.systems.finite_difference import FiniteDifferenceConfig
from fl_drake.systems.joint_encoder import EncoderConfig
from fl_drake.systems.trajectory_source import SinusoidalTrajectoryConfig

TC = 1e-3

THREE_LINK = """<?xml version="1.0"?>
<robot name="three_link">
  <link name="base"/>
  {links}
  {joints}
</robot>
"""


def _three_link_urdf() -> str:
    links, joints = [], []
    axes = ("0 1 0", "1 0 0", "0 1 0")
    for i in range(3):
        links.append(f'<link name="l{i}"><inertial><origin xyz="0.02 0 0.15"/><mass value="{1.5 - 0.4 * i}"/>'
                     f'<inertia ixx="0.02" ixy="0" ixz="0" iyy="0.025" iyz="0" izz="0.008"/></inertial></link>')
        parent = "base" if i == 0 else f"l{i - 1}"
        origin = "0 0 0" if i == 0 else "0 0 0.3"
        joints.append(f'<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>'
                      f'<origin xyz="{origin}"/><axis xyz="{axes[i]}"/>'
                      f'<limit lower="-3" upper="3" effort="60" velocity="5"/></joint>'
                      f'<transmission name="t{i}"><type>transmission_interface/SimpleTransmission</type>'
                      f'<joint name="j{i}"><hardwareInterface>EffortJointInterface</hardwareInterface></joint>'
                      f'<actuator name="a{i}"><mechanicalReduction>1</mechanicalReduction></actuator></transmission>')
    return THREE_LINK.format(links="\n  ".join(links), joints="\n  ".join(joints))


THREE_LINK_TRAJECTORY = SinusoidalTrajectoryConfig(center=(0.0, 0.6, -0.8), amplitude=(0.5, 0.3, 0.4),
                                                   harmonic=(1, 1, 2), base_period_s=2.0)


def _simulate(tracking, duration):
    simulator = Simulator(tracking.diagram)
    context = simulator.get_mutable_context()
    tracking.set_initial_state(context)
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    return context


def _log(tracking, context, name):
    return tracking.loggers[name].FindLog(context).data().T


def _rms_error(tracking, context, last_s):
    n = tracking.plant.num_positions()
    state = _log(tracking, context, "state")
    desired = _log(tracking, context, "desired")
    t = tracking.loggers["state"].FindLog(context).sample_times()
    mask = t >= t[-1] - last_s
    return np.sqrt(np.mean((state[mask, :n] - desired[mask, :n]) ** 2, axis=0))


def test_named_systems_ports_and_initial_state():
    tracking = build_tracking_diagram(TrackingDiagramConfig(controller="learned"))
    names = {s.get_name() for s in tracking.diagram.GetSystems()}
    assert {"plant", "encoder", "estimator", "controller", "trajectory", "residual_target", "learner"} <= names
    for port in ("plant_state", "actuation", "desired_state"):
        assert tracking.diagram.HasOutputPort(port)
    q0, v0, _ = tracking.config.trajectory.evaluate(0.0)
    np.testing.assert_array_equal(tracking.initial_state, np.concatenate((q0, v0)))
    assert not v0.any()  # the task starts at rest
    assert tracking.perturbation is not None and len(tracking.perturbation.bodies) == 7
    oracle = build_tracking_diagram(TrackingDiagramConfig(controller="oracle"))
    assert oracle.perturbation is None and oracle.learner is None and oracle.target is None


def _inverse_dynamics(plant, context, q, v, a):
    plant.SetPositionsAndVelocities(context, np.concatenate((q, v)))
    forces = MultibodyForces_[float](plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, a, forces)


def test_every_training_target_is_the_true_missing_torque():
    """Ideal encoder, no friction: Y_k = ΔM(q) q̈ + Δn(q, q̇) at the sample's own state (q, q̇) = X, to 1e-8.

    q̈ of step j is the plant's own acceleration (v_{j+1} - v_j) / Tc from the logged true state; ΔM q̈ + Δn is
    the true minus the nominal inverse dynamics at (q_j, v_j, q̈_j). Y contains the learned ε that acted over
    step j, so any misalignment of u, ε or the sample by one period fails this test.
    """
    config = TrackingDiagramConfig(controller="learned", log_training=True,
                                   learner=LearnerOptions(acceleration_input="commanded"))
    tracking = build_tracking_diagram(config)
    context = _simulate(tracking, 0.6)
    state = _log(tracking, context, "state")
    X = _log(tracking, context, "training_input")
    Y = _log(tracking, context, "training_target")
    valid = _log(tracking, context, "training_valid")[:, 0] > 0.5
    eps = _log(tracking, context, "correction")
    assert valid.sum() >= state.shape[0] - 3 and np.abs(eps).max() > 1.0  # learning is active: ε matters in Y
    true_plant = tracking.plant
    true_context = true_plant.CreateDefaultContext()
    nominal_context = tracking.nominal_context.Clone()
    worst = 0.0
    for k in np.flatnonzero(valid):
        j = k - 1  # the sample's step (lag 1)
        q, v = state[j, :7], state[j, 7:]
        a = (state[j + 1, 7:] - v) / TC
        missing = (_inverse_dynamics(true_plant, true_context, q, v, a)
                   - _inverse_dynamics(tracking.nominal_plant, nominal_context, q, v, a))
        np.testing.assert_allclose(X[k, :14], state[j], rtol=0, atol=1e-12)
        worst = max(worst, np.max(np.abs(Y[k] - missing)))
    assert worst < 1e-8, worst


def test_smoothed_samples_are_paired_with_the_command_of_their_own_step():
    """With a 5-sample SG window (lag 2) X holds the applied state of step k - 2 and Y uses u, ε of step k - 2."""
    config = TrackingDiagramConfig(controller="learned", log_training=True,
                                   estimator=FiniteDifferenceConfig(period_s=TC, smoothing_window=5),
                                   learner=LearnerOptions(acceleration_input="measured"))
    tracking = build_tracking_diagram(config)
    context = _simulate(tracking, 0.3)
    state = _log(tracking, context, "state")
    X, Y = _log(tracking, context, "training_input"), _log(tracking, context, "training_target")
    valid = _log(tracking, context, "training_valid")[:, 0] > 0.5
    u, eps = _log(tracking, context, "commanded_acceleration"), _log(tracking, context, "correction")
    nominal, nominal_context = tracking.nominal_plant, tracking.nominal_context.Clone()
    assert valid.sum() > 250
    for k in np.flatnonzero(valid):
        j = k - 2
        np.testing.assert_allclose(X[k, :14], state[j], rtol=0, atol=1e-12)
        nominal.SetPositions(nominal_context, X[k, :7])
        expected = nominal.CalcMassMatrix(nominal_context) @ (u[j] - X[k, 14:]) + eps[j]
        np.testing.assert_allclose(Y[k], expected, rtol=1e-10, atol=1e-9)


def test_a_user_model_file_is_served(tmp_path):
    path = tmp_path / "three_link.urdf"
    path.write_text(_three_link_urdf())
    base = TrackingDiagramConfig(trajectory=THREE_LINK_TRAJECTORY, model_path=path, weld_frame="base",
                                 controller="oracle", mismatch=0.3)
    oracle = build_tracking_diagram(base)
    assert oracle.plant.num_positions() == 3 and oracle.end_effector_frame == "l2"
    oracle_error = _rms_error(oracle, _simulate(oracle, 2.0), 1.0)
    nominal = build_tracking_diagram(replace(base, controller="nominal"))
    nominal_error = _rms_error(nominal, _simulate(nominal, 2.0), 1.0)
    learned = build_tracking_diagram(replace(base, controller="learned"))
    learned_error = _rms_error(learned, _simulate(learned, 2.0), 1.0)
    assert oracle_error.max() < 1e-3
    assert nominal_error.max() > 5.0 * oracle_error.max()
    assert np.all(learned_error < nominal_error)


def test_a_plant_building_callable_is_served():
    def add_robot(plant: MultibodyPlant):
        (instance,) = Parser(plant).AddModelsFromString(_three_link_urdf(), "urdf")
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance))
        return instance

    tracking = build_tracking_diagram(TrackingDiagramConfig(trajectory=THREE_LINK_TRAJECTORY, model_builder=add_robot,
                                                            controller="nominal", end_effector_frame="l1"))
    assert tracking.nominal_plant.num_positions() == 3 and tracking.end_effector_frame == "l1"
    assert np.all(np.isfinite(_log(tracking, _simulate(tracking, 0.2), "state")))


def test_the_iiwa_file_passed_as_a_path_matches_the_default_model():
    by_path = build_tracking_diagram(TrackingDiagramConfig(controller="oracle", model_path=IIWA7_URDF,
                                                           weld_frame="iiwa_link_0",
                                                           end_effector_frame="iiwa_link_ee"))
    reference = MultibodyPlant(0.0)
    add_iiwa7(reference)
    reference.Finalize()
    context, ref_context = by_path.plant.CreateDefaultContext(), reference.CreateDefaultContext()
    q = np.linspace(-1.0, 1.0, 7)
    by_path.plant.SetPositions(context, q)
    reference.SetPositions(ref_context, q)
    np.testing.assert_allclose(by_path.plant.CalcMassMatrix(context), reference.CalcMassMatrix(ref_context))


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"controller": "mpc"}, "TrackingDiagramConfig.controller"),
        ({"mismatch": 1.0}, "TrackingDiagramConfig.mismatch"),
        ({"mismatch": -0.1}, "TrackingDiagramConfig.mismatch"),
        ({"seed": -1}, "TrackingDiagramConfig.seed"),
        ({"perturbation_distribution": "normal"}, "TrackingDiagramConfig.perturbation_distribution"),
        ({"control_period_s": 0.0}, "TrackingDiagramConfig.control_period_s"),
        ({"encoder": EncoderConfig(period_s=2e-3)}, r"TrackingDiagramConfig.encoder.period_s"),
        ({"model_path": "/nonexistent/robot.urdf"}, "TrackingDiagramConfig.model_path"),
        ({"learner": {"capacity": 10}}, "TrackingDiagramConfig.learner"),
    ],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TrackingDiagramConfig(**kwargs)


@pytest.mark.parametrize("acceleration_scale", ["common", "per_joint"])
def test_gp_input_scales_follow_the_task_ranges(acceleration_scale):
    """q, q̇: 2A, 2Amω0 per joint (floor 10 % of the block's max); q̈: max 2A(mω0)² for all, or per joint."""
    options = LearnerOptions(acceleration_scale=acceleration_scale)
    tracking = build_tracking_diagram(TrackingDiagramConfig(controller="learned", learner=options))
    gp = tracking.learner.gp_in(tracking.learner.GetMyContextFromRoot(tracking.diagram.CreateDefaultContext()))
    amplitude = np.array([0.6, 0.4, 0.3, 0.5, 0.5, 0.4, 0.0])  # iiwa_default, 4 s period
    omega = np.pi / 2.0 * np.array([1, 1, 2, 1, 2, 2, 1])
    position = np.array([1.2, 0.8, 0.6, 1.0, 1.0, 0.8, 0.12])  # joint 7 at rest: 10 % of 1.2
    velocity = np.maximum(2.0 * amplitude * omega, 0.1 * np.pi)  # largest: joint 5, 2 * 0.5 * π
    per_joint = np.maximum(2.0 * amplitude * omega**2, 0.1 * np.pi**2)  # largest: joint 5, 2 * 0.5 * π²
    acceleration = np.full(7, np.pi**2) if acceleration_scale == "common" else per_joint
    np.testing.assert_allclose(gp.input_scale, np.concatenate((position, velocity, acceleration)), rtol=1e-12)
    assert gp.kernel.lengthscales == (1.0,) * 21


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"capacity": 0}, "LearnerOptions.capacity"),
        ({"acceleration_scale": "per_block"}, "LearnerOptions.acceleration_scale"),
        ({"lengthscale_factor": -1.0}, "LearnerOptions.lengthscale_factor"),
        ({"acceleration_input": "u"}, "LearnerOptions.acceleration_input"),
        ({"state_source": "x"}, "LearnerOptions.state_source"),
    ],
)
def test_bad_learner_options_raise(kwargs, match):
    with pytest.raises(ValueError, match=match):
        LearnerOptions(**kwargs)


def test_trajectory_of_the_wrong_dimension_raises_at_build():
    with pytest.raises(ValueError, match="TrackingDiagramConfig.trajectory: expected 7 joints"):
        build_tracking_diagram(TrackingDiagramConfig(trajectory=THREE_LINK_TRAJECTORY))
