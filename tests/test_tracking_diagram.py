"""build_tracking_diagram: wiring, timing alignment of the training pairs, user model files, configs."""

from __future__ import annotations

import pickle
from dataclasses import replace

import numpy as np
import pytest
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces_
from pydrake.systems.analysis import Simulator

from fl_drake.config import EstimatorConfig, ResidualLearningConfig, SensingConfig
from fl_drake.config.disturbances import Disturbances
from fl_drake.config.sensing import acceleration_average_weights, causal_slope_weights
from fl_drake.controller.trajectory_source import SinusoidalTrajectory, SinusoidalTrajectoryConfig
from fl_drake.diagrams.tracking import TrackingDiagramConfig, build_tracking_diagram
from fl_drake.learning import GPConfig
from fl_drake.models import IIWA7_URDF, add_iiwa7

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


def add_three_link(plant: MultibodyPlant):
    """A module-level model builder (picklable by name)."""
    (instance,) = Parser(plant).AddModelsFromString(_three_link_urdf(), "urdf")
    plant.WeldFrames(plant.world_frame(), plant.GetFrameByName("base", instance))
    return instance


THREE_LINK_TRAJECTORY = SinusoidalTrajectoryConfig(center=(0.0, 0.6, -0.8), amplitude=(0.5, 0.3, 0.4),
                                                   harmonic=(1, 1, 2), base_period_s=2.0)


def _simulate(tracking, duration):
    simulator = Simulator(tracking.diagram)
    context = simulator.get_mutable_context()
    tracking.set_initial_state(context)
    simulator.Initialize()
    simulator.AdvanceTo(duration)
    return tracking.logs(context)


def _rms_error(tracking, logs, last_s):
    n = tracking.plant.num_positions()
    mask = logs["t"] >= logs["t"][-1] - last_s
    return np.sqrt(np.mean((logs["state"][mask, :n] - logs["desired"][mask, :n]) ** 2, axis=0))


def test_named_systems_ports_and_initial_state():
    tracking = build_tracking_diagram(TrackingDiagramConfig(controller="learned"))
    names = {s.get_name() for s in tracking.diagram.GetSystems()}
    assert {"plant", "encoder", "controller", "log"} <= names
    inside = {s.get_name() for s in tracking.controller.diagram.GetSystems()}
    assert {"trajectory", "estimator", "law", "pairing", "learner"} <= inside
    for port in ("plant_state", "torque", "desired_state"):
        assert tracking.diagram.HasOutputPort(port)
    q0, v0, _ = tracking.config.trajectory.evaluate(0.0)
    np.testing.assert_array_equal(tracking.initial_state, np.concatenate((q0, v0)))
    assert not v0.any()  # the task starts at rest
    assert tracking.perturbation is not None and len(tracking.perturbation.bodies) >= 7
    oracle = build_tracking_diagram(TrackingDiagramConfig(controller="oracle"))
    assert oracle.perturbation is None and oracle.learner is None and not oracle.controller.learners
    assert "estimator" in {s.get_name() for s in oracle.controller.diagram.GetSystems()}
    assert tracking.gp_metadata["inputs"] == ["q"] * 7 + ["qdot"] * 7 + ["u"] * 7


def test_the_reference_is_sampled_at_the_ticks():
    """With a period the source holds the reference of t_k over the step; without, it follows time."""
    config = SinusoidalTrajectoryConfig.iiwa_default()
    sampled, continuous = SinusoidalTrajectory(config, period_s=TC), SinusoidalTrajectory(config)
    for t, tick in ((0.0, 0.0), (0.37, 0.37), (2.9004, 2.9), (11.3009, 11.3)):
        values = []
        for system in (sampled, continuous):
            context = system.CreateDefaultContext()
            context.SetTime(t)
            values.append(system.get_desired_state_output_port().Eval(context).copy())
        np.testing.assert_allclose(values[0], np.concatenate(config.evaluate(tick)), rtol=0, atol=1e-12)
        np.testing.assert_allclose(values[1], np.concatenate(config.evaluate(t)), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="SinusoidalTrajectory.period_s: expected None or a finite value > 0"):
        SinusoidalTrajectory(config, period_s=-1.0)


def _inverse_dynamics(plant, context, q, v, a):
    plant.SetPositionsAndVelocities(context, np.concatenate((q, v)))
    forces = MultibodyForces_[float](plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, a, forces)


def _missing_torque(tracking, state, step):
    """ΔM q̈ + Δn of step j: true minus nominal inverse dynamics at the plant's own (q_j, v_j, (v_{j+1} − v_j)/Tc)."""
    q, v = state[step, :7], state[step, 7:]
    a = (state[step + 1, 7:] - v) / TC
    return (_inverse_dynamics(tracking.plant, tracking.plant.CreateDefaultContext(), q, v, a)
            - _inverse_dynamics(tracking.nominal_plant, tracking.nominal_context.Clone(), q, v, a))


def test_every_training_target_is_the_true_missing_torque():
    """Ideal encoder, no friction: Y_k = ΔM(q) q̈ + Δn(q, q̇) at the sample's own state (q, q̇) = X, to 1e-8.

    q̈ of step j is the plant's own acceleration (v_{j+1} − v_j) / Tc from the logged true state; ΔM q̈ + Δn is
    the true minus the nominal inverse dynamics at (q_j, v_j, q̈_j). Y contains the learned ε that acted over
    step j, so any misalignment of u, ε or the sample by one period fails this test.
    """
    # the stated lag's pairs from the first tick (the delay search's warm-up and its own pairs: test_delay_search)
    # the plain pair Y (with the inertia-error estimate on, the GP's target is Y − ΔM̂ q̈: test_residual_targets)
    stated_lag = ResidualLearningConfig(max_unannounced_delay_s=0.0, inertia_memory_s=0.0)
    tracking = build_tracking_diagram(TrackingDiagramConfig(controller="learned", log_training=True,
                                                            learning=stated_lag))
    assert tracking.config.estimator == EstimatorConfig()  # ideal sensing: central differences
    logs = _simulate(tracking, 0.6)
    state, X, Y = logs["state"], logs["training_input"], logs["training_target"]
    valid = logs["training_valid"] > 0.5
    assert valid.sum() >= state.shape[0] - 4 and np.abs(logs["correction"]).max() > 1.0  # ε matters in Y
    worst = 0.0
    for k in np.flatnonzero(valid):
        j = k - 1  # the sample's step (lag 1)
        np.testing.assert_allclose(X[k, :14], state[j], rtol=0, atol=1e-12)
        np.testing.assert_allclose(X[k, 14:], logs["commanded_acceleration"][j], rtol=0, atol=1e-12)
        worst = max(worst, np.max(np.abs(Y[k] - _missing_torque(tracking, state, j))))
    assert worst < 1e-8, worst


def test_smoothed_samples_pair_the_window_averages_of_u_and_eps():
    """A 5-sample SG window (lag 2): Y = M̂(q_X)(ū − q̈) + ε̄ with the weights (2, 3, 2)/7 on steps k − 3 … k − 1.

    Exact, from the logged u and ε and the plant's own step accelerations; and, since M̂ moves little over 3 ms,
    within 1e-3 of the weighted true missing torque Σ w_j Δτ_j.
    """
    estimator = EstimatorConfig(smoothing_window=5)
    tracking = build_tracking_diagram(TrackingDiagramConfig(controller="learned", log_training=True,
                                                            estimator=estimator,
                                                            learning=ResidualLearningConfig(inertia_memory_s=0.0)))
    logs = _simulate(tracking, 0.3)
    state, X, Y = logs["state"], logs["training_input"], logs["training_target"]
    u, eps = logs["commanded_acceleration"], logs["correction"]
    weights = acceleration_average_weights(estimator, TC)[::-1]  # oldest first: steps j − 1, j, j + 1
    nominal, nominal_context = tracking.nominal_plant, tracking.nominal_context.Clone()
    valid = np.flatnonzero(logs["training_valid"] > 0.5)
    assert valid.size > 250
    worst_model = 0.0
    for k in valid:
        j = k - 2
        steps = np.arange(j - 1, j + 2)
        np.testing.assert_allclose(X[k, :14], state[j], rtol=0, atol=1e-12)
        a = (state[steps + 1, 7:] - state[steps, 7:]) / TC
        nominal.SetPositions(nominal_context, X[k, :7])
        expected = nominal.CalcMassMatrix(nominal_context) @ (weights @ u[steps] - weights @ a) + weights @ eps[steps]
        np.testing.assert_allclose(Y[k], expected, rtol=1e-9, atol=1e-8)
        missing = sum(w * _missing_torque(tracking, state, s) for w, s in zip(weights, steps, strict=True))
        worst_model = max(worst_model, np.max(np.abs(Y[k] - missing)))
    assert worst_model < 1e-3, worst_model


@pytest.mark.parametrize(("stated", "unstated"), [(2, 0), (0, 2), (1, 1)])
def test_a_measurement_delay_delays_the_estimate_by_exactly_its_periods(stated, unstated):
    """A delay of d periods (stated in the sensing config and/or an unstated disturbance): the estimate the
    controller applied at tick j (X of the pair of step j = k − lag) is the plant's own (q, v) of step j − d, and
    Y = M̂(q_X)(u_j − q̈_s) + ε_j with the plant's acceleration of step s = j − (unstated delay), to 1e-8: the lag
    counts the stated delay only: the delay search is off here (with it the unstated delay is found,
    ``tests/test_delay_search.py``)."""
    config = TrackingDiagramConfig(controller="learned", log_training=True,
                                   sensing=SensingConfig(delay_s=stated * TC),
                                   disturbances=Disturbances(delay_s=unstated * TC, pulses=()),
                                   # the plain pair Y and no trust region (with it and the search off, the
                                   # unstated delay makes the loop clip more: 76 valid pairs in 0.3 s at (0, 2))
                                   learning=ResidualLearningConfig(max_unannounced_delay_s=0.0,
                                                                   inertia_memory_s=0.0, extrapolation_limit=0.0))
    tracking = build_tracking_diagram(config)
    logs = _simulate(tracking, 0.3)
    state, X, Y = logs["state"], logs["training_input"], logs["training_target"]
    u, eps = logs["commanded_acceleration"], logs["correction"]
    lag, delay = 1 + stated, stated + unstated
    nominal, nominal_context = tracking.nominal_plant, tracking.nominal_context.Clone()
    valid = np.flatnonzero(logs["training_valid"] > 0.5)
    assert valid.size > 200 and valid[0] <= lag + 3  # an unstated delay makes the loop clip a few steps
    for k in valid:
        j = k - lag
        np.testing.assert_allclose(X[k, :14], state[max(j - delay, 0)], rtol=0, atol=1e-12)
        np.testing.assert_allclose(X[k, 14:], u[j], rtol=0, atol=1e-12)
        s = j - unstated  # before t = 0 the delay line repeats q_0: the plant was at rest
        a = (state[s + 1, 7:] - state[s, 7:]) / TC if s >= 0 else np.zeros(7)
        nominal.SetPositions(nominal_context, X[k, :7])
        np.testing.assert_allclose(Y[k], nominal.CalcMassMatrix(nominal_context) @ (u[j] - a) + eps[j],
                                   rtol=1e-9, atol=1e-8)


def test_the_estimate_of_step_0_is_the_initial_state_at_rest():
    """The initialization event: before the first update the controller sees (q_0, 0)."""
    tracking = build_tracking_diagram(TrackingDiagramConfig(controller="learned"))
    simulator = Simulator(tracking.diagram)
    tracking.set_initial_state(simulator.get_mutable_context())
    simulator.Initialize()
    estimate = tracking.estimator.get_estimated_state_output_port().Eval(
        tracking.estimator.GetMyContextFromRoot(simulator.get_context()))
    np.testing.assert_array_equal(estimate, tracking.initial_state)


def test_a_user_model_file_is_served(tmp_path):
    """A 3-link arm: the oracle at its floor, nominal ≥ 5× off, learned within 3× of the oracle after 2 s."""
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
    assert np.all(nominal_error > 5.0 * oracle_error)
    assert np.all(learned_error < 3.0 * oracle_error), learned_error / oracle_error


def test_a_plant_building_callable_is_served_and_pickled():
    config = TrackingDiagramConfig(trajectory=THREE_LINK_TRAJECTORY, model_builder=add_three_link,
                                   controller="nominal", end_effector_frame="l1")
    assert pickle.loads(pickle.dumps(config)) == config
    tracking = build_tracking_diagram(config)
    assert tracking.nominal_plant.num_positions() == 3 and tracking.end_effector_frame == "l1"
    assert np.all(np.isfinite(_simulate(tracking, 0.2)["state"]))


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


def test_sensor_aware_defaults_are_resolved_and_explicit_settings_kept():
    config = TrackingDiagramConfig(sensing=SensingConfig(encoder_bits=16))
    resolved = config.resolved()
    scale = np.pi**2  # largest acceleration range 2A(mω0)² of the default task: joint 5, 2 · 0.5 · π²
    assert config.acceleration_scale == pytest.approx(scale)
    assert resolved.estimator == config.sensing.recommended_estimator(TC, scale)
    assert resolved.learning.gp == config.sensing.recommended_gp(resolved.estimator, TC, scale)
    assert config.estimator is None and config.learning.gp is None  # the config itself is not changed
    explicit = replace(config, estimator=EstimatorConfig(smoothing_window=7), learning=ResidualLearningConfig(
        gp=GPConfig(noise_variance=0.5)))
    assert explicit.resolved().estimator.smoothing_window == 7
    assert explicit.resolved().learning.gp.noise_variance == 0.5
    assert build_tracking_diagram(config).config == resolved


def test_the_controllers_velocity_filter_follows_the_stated_sensor():
    """16 bit: σ_m = 2π/2¹⁶/√12; the backward difference (√2 σ_m/Tc = 0.039 rad/s) and the 5-sample quadratic slope
    (0.031) leave more than 0.8 % of the task's velocity scale π rad/s (0.025), the 7-sample one (0.019) does not;
    20 bit, ideal and any stated friction: the backward difference. Nominal and learned controllers use the same
    estimate."""
    assert TrackingDiagramConfig().velocity_scale == pytest.approx(np.pi)  # joint 5: 2 · 0.5 · π
    sigma = 2 * np.pi / 2**16 / np.sqrt(12)
    for window, expected in ((2, False), (5, False), (7, True)):
        c = np.array([1.0, -1.0]) / TC if window == 2 else causal_slope_weights(window, 2, TC)
        assert (np.linalg.norm(c) * sigma <= 0.008 * np.pi) == expected
    for controller in ("learned", "nominal"):
        coarse = build_tracking_diagram(TrackingDiagramConfig(controller=controller,
                                                              sensing=SensingConfig(encoder_bits=16)))
        np.testing.assert_array_equal(coarse.estimator.velocity_weights, causal_slope_weights(7, 2, TC))
        for fine in (TrackingDiagramConfig(controller=controller, sensing=SensingConfig(encoder_bits=20)),
                     TrackingDiagramConfig(controller=controller),
                     TrackingDiagramConfig(controller=controller, sensing=SensingConfig(encoder_bits=16),
                                           friction=True)):
            np.testing.assert_allclose(build_tracking_diagram(fine).estimator.velocity_weights, [1 / TC, -1 / TC])


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"controller": "mpc"}, "TrackingDiagramConfig.controller"),
        ({"mismatch": 1.0}, "TrackingDiagramConfig.mismatch"),
        ({"mismatch": "0.2"}, "TrackingDiagramConfig.mismatch"),
        ({"seed": -1}, "TrackingDiagramConfig.seed"),
        ({"seed": 1.0}, "TrackingDiagramConfig.seed"),
        ({"distribution": "normal"}, "TrackingDiagramConfig.distribution"),
        ({"period_s": 0.0}, "TrackingDiagramConfig.period_s"),
        ({"period_s": "1e-3"}, "TrackingDiagramConfig.period_s"),
        ({"gains": (100.0, 20.0)}, "TrackingDiagramConfig.gains"),
        ({"sensing": 20}, "TrackingDiagramConfig.sensing"),
        ({"sensing": SensingConfig(delay_s=1.5e-3)}, "TrackingDiagramConfig.sensing.delay_s"),
        ({"estimator": {"smoothing_window": 5}}, "TrackingDiagramConfig.estimator"),
        ({"learning": {"capacity": 10}}, "TrackingDiagramConfig.learning"),
        ({"friction": "yes"}, "TrackingDiagramConfig.friction"),
        ({"disturbances": None}, "TrackingDiagramConfig.disturbances"),
        ({"payload": 2.0}, "TrackingDiagramConfig.payload"),
        ({"initial_gp": 3}, "TrackingDiagramConfig.initial_gp"),
        ({"model_path": "/nonexistent/robot.urdf"}, "TrackingDiagramConfig.model_path"),
        ({"model_builder": "add_iiwa7"}, "TrackingDiagramConfig.model_builder"),
        ({"log_training": 1}, "TrackingDiagramConfig.log_training"),
        ({"trajectory": (0.1, 0.2)}, "TrackingDiagramConfig.trajectory"),
    ],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        TrackingDiagramConfig(**kwargs)


@pytest.mark.parametrize("acceleration_scale", ["common", "per_joint"])
def test_gp_input_scales_follow_the_task_ranges(acceleration_scale):
    """q, q̇: 2A, 2Amω0 per joint (floor 10 % of the block's max); q̈: max 2A(mω0)² for all, or per joint."""
    learning = ResidualLearningConfig(acceleration_scale=acceleration_scale)
    tracking = build_tracking_diagram(TrackingDiagramConfig(controller="learned", learning=learning))
    gp = tracking.gp(tracking.diagram.CreateDefaultContext())
    amplitude = np.array([0.6, 0.4, 0.3, 0.5, 0.5, 0.4, 0.0])  # iiwa_default, 4 s period
    omega = np.pi / 2.0 * np.array([1, 1, 2, 1, 2, 2, 1])
    position = np.array([1.2, 0.8, 0.6, 1.0, 1.0, 0.8, 0.12])  # joint 7 at rest: 10 % of 1.2
    velocity = np.maximum(2.0 * amplitude * omega, 0.1 * np.pi)  # largest: joint 5, 2 * 0.5 * π
    per_joint = np.maximum(2.0 * amplitude * omega**2, 0.1 * np.pi**2)  # largest: joint 5, 2 * 0.5 * π²
    acceleration = np.full(7, np.pi**2) if acceleration_scale == "common" else per_joint
    np.testing.assert_allclose(gp.input_scale, np.concatenate((position, velocity, acceleration)), rtol=1e-12)
    assert gp.kernel.lengthscales == (1.0,) * 21


def test_disturbances_are_wired_and_the_true_plant_scaled():
    disturbances = Disturbances(torque_noise_std=0.1, position_noise_std=1e-5, delay_s=2e-3,
                                plant_scaling={"iiwa_link_7.mass": 1.5}, pulses=())
    tracking = build_tracking_diagram(TrackingDiagramConfig(controller="nominal", disturbances=disturbances))
    names = {s.get_name() for s in tracking.diagram.GetSystems()}
    assert {"torque_noise", "position_noise", "measurement_delay"} <= names
    context = tracking.diagram.CreateDefaultContext()
    tracking.set_initial_state(context)
    link = tracking.plant.GetBodyByName("iiwa_link_7")
    default = tracking.plant.CreateDefaultContext()
    plant_context = tracking.plant.GetMyContextFromRoot(context)
    assert link.get_mass(plant_context) == pytest.approx(1.5 * link.get_mass(default), rel=1e-12)


def test_trajectory_of_the_wrong_dimension_raises_at_build():
    with pytest.raises(ValueError, match="TrackingDiagramConfig.trajectory: expected 7 joints"):
        build_tracking_diagram(TrackingDiagramConfig(trajectory=THREE_LINK_TRAJECTORY))
