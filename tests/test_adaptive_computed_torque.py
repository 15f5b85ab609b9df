"""AdaptiveComputedTorqueController: τ = Yθ̂ − K_D s against M, C, g from Drake; one adaptation step; closed loop."""

from __future__ import annotations

import numpy as np
import pytest
from _helpers import (
    iiwa_plant,
    pendubot_plant,
    polarised_torque,
    regressor_by_parameter_steps,
    signs_perturbed_context,
    two_link_plant,
    two_link_urdf,
)
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.primitives import LogVectorOutput

from fl_drake.config.sensing import SensingConfig, causal_slope_weights
from fl_drake.controller.adaptive_computed_torque import AdaptiveComputedTorqueController, AdaptiveGains
from fl_drake.controller.trajectory_source import SinusoidalTrajectory, SinusoidalTrajectoryConfig
from fl_drake.perturbation import perturb_inertial_parameters

N, P, TC = 7, 70, 1e-3
URDF_MASSES = (2.7025, 2.7258, 3.175, 2.73, 1.69, 1.8, 0.4)  # models/iiwa7/iiwa7.urdf
# Two links in space (joint axes y then x), actuators declared in reverse joint order.
REVERSED_TWO_LINK = two_link_urdf("""\
  <link name="l1"><inertial><origin xyz="0.02 0 -0.2"/><mass value="1.3"/>
    <inertia ixx="0.02" ixy="0.001" ixz="0" iyy="0.03" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0.05 0.01 -0.15"/><mass value="0.7"/>
    <inertia ixx="0.01" ixy="0" ixz="0.002" iyy="0.012" iyz="0" izz="0.004"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="30" velocity="10"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/><origin xyz="0 0 -0.4"/>
    <axis xyz="1 0 0"/><limit lower="-3" upper="3" effort="12" velocity="10"/></joint>
""", actuator_order=(2, 1))


@pytest.fixture(scope="module")
def iiwa():
    return iiwa_plant()


def _independent_regressor(plant, q, v, v_r, a_r):
    """Columns of Y by linearity: τ(θ + e_k) − τ(θ) on double contexts (bodies link 1..7, θ as the controller's)."""
    return regressor_by_parameter_steps(plant, [f"iiwa_link_{i}" for i in range(1, 8)], q, v, v_r, a_r)


def _fixed(controller, x, desired):
    context = controller.CreateDefaultContext()
    controller.get_estimated_state_input_port().FixValue(context, x)
    controller.get_desired_state_input_port().FixValue(context, desired)
    return context


def _random_inputs(seed):
    rng = np.random.default_rng(seed)
    x = np.concatenate((rng.uniform(-1.5, 1.5, N), rng.uniform(-1, 1, N)))
    desired = np.concatenate((x[:N] + rng.uniform(-0.05, 0.05, N), x[N:] + rng.uniform(-0.2, 0.2, N),
                              rng.uniform(-2, 2, N)))
    return x, desired


def _references(x, desired, sliding):
    q, v = x[:N], x[N:]
    e, e_dot = q - desired[:N], v - desired[N:2 * N]
    v_r = desired[N:2 * N] - sliding * e
    a_r = desired[2 * N:] - sliding * e_dot
    return q, v, v_r, a_r, v - v_r


def test_actuation_equals_the_slotine_li_law_with_true_parameters(iiwa):
    sliding = np.array([8.0, 9, 10, 11, 12, 13, 14])
    kd = np.array([20.0, 25, 6, 6, 0.2, 0.1, 0.01])
    gains = AdaptiveGains(sliding_gain=tuple(sliding), kd=tuple(kd), gamma=0.0)
    controller = AdaptiveComputedTorqueController(iiwa, iiwa.CreateDefaultContext(), gains, period_s=TC)
    reference = iiwa.CreateDefaultContext()
    for seed in range(3):
        x, desired = _random_inputs(seed)
        context = _fixed(controller, x, desired)
        q, v, v_r, a_r, s = _references(x, desired, sliding)
        expected = polarised_torque(iiwa, reference, q, v, v_r, a_r) - kd * s
        assert np.max(np.abs(expected)) > 1.0
        np.testing.assert_allclose(controller.get_actuation_output_port().Eval(context), expected, rtol=0, atol=1e-9)
        np.testing.assert_allclose(controller.get_generalized_force_output_port().Eval(context), expected, rtol=0,
                                   atol=1e-9)
        assert controller.get_saturated_output_port().Eval(context)[0] == 0.0
    estimate = controller.get_parameter_estimate_output_port().Eval(context)
    np.testing.assert_allclose(estimate[::10], URDF_MASSES, rtol=0, atol=1e-12)


def test_actuator_order_differs_from_joint_order():
    plant = two_link_plant(REVERSED_TWO_LINK)
    controller = AdaptiveComputedTorqueController(plant, gains=AdaptiveGains(sliding_gain=5.0, kd=(2.0, 3.0)),
                                                  period_s=TC)
    x, desired = np.array([0.3, -0.5, 1.0, -2.0]), np.array([0.25, -0.45, 0.5, -1.0, 2.0, 3.0])
    context = _fixed(controller, x, desired)
    e, e_dot = x[:2] - desired[:2], x[2:] - desired[2:4]
    v_r, a_r = desired[2:4] - 5.0 * e, desired[4:] - 5.0 * e_dot
    tau = polarised_torque(plant, plant.CreateDefaultContext(), x[:2], x[2:], v_r, a_r) - np.array([2.0, 3.0]) * (
        x[2:] - v_r)
    np.testing.assert_allclose(controller.get_generalized_force_output_port().Eval(context), tau, rtol=0, atol=1e-12)
    np.testing.assert_allclose(controller.get_actuation_output_port().Eval(context), tau[::-1], rtol=0, atol=1e-12)


def test_default_kd_is_sliding_gain_times_nominal_mass_diagonal_and_saturation(iiwa):
    context = signs_perturbed_context(iiwa, 4)
    q0 = np.array([0.0, 0.7, 0.0, -1.2, 0.0, 0.6, 0.0])
    iiwa.SetPositions(context, q0)
    controller = AdaptiveComputedTorqueController(iiwa, context, period_s=TC)
    assert AdaptiveGains().sliding_gain == 40.0  # the default (benchmarks/bench_adaptive_gains.py)
    np.testing.assert_allclose(controller.kd, 40.0 * np.diag(iiwa.CalcMassMatrix(context)), rtol=1e-14)
    x = np.concatenate((q0, np.zeros(N)))
    desired = np.concatenate((q0, np.zeros(N), np.full(N, 400.0)))  # far beyond every effort limit
    fixed = _fixed(controller, x, desired)
    limits = np.array([176.0, 176, 110, 110, 110, 40, 40])  # the model file's effort limits
    actuation = controller.get_actuation_output_port().Eval(fixed)
    assert controller.get_saturated_output_port().Eval(fixed)[0] == 1.0
    assert np.all(np.abs(actuation) <= limits) and np.any(np.abs(actuation) == limits)


def test_one_adaptation_step_is_minus_tc_gamma_y_transpose_s(iiwa):
    context = iiwa.CreateDefaultContext()
    perturb_inertial_parameters(iiwa, context, 0.2, 7)
    probe = AdaptiveComputedTorqueController(iiwa, context, AdaptiveGains(sliding_gain=10.0), period_s=TC)
    theta0 = probe.get_parameter_estimate_output_port().Eval(probe.CreateDefaultContext()).copy()
    x, desired = _random_inputs(11)
    q, v, v_r, a_r, s = _references(x, desired, 10.0)
    Y = _independent_regressor(iiwa, q, v, v_r, a_r)
    gamma = np.linspace(0.5, 2.0, P)
    free = theta0 - TC * gamma * (Y.T @ s)
    # Box bounds, one of them active after the step: the parameter that moves most stops half-way.
    lower, upper = np.full(P, -np.inf), np.full(P, np.inf)
    k = int(np.argmax(np.abs(free - theta0)))
    bound = 0.5 * (free[k] + theta0[k])
    (lower if free[k] < theta0[k] else upper)[k] = bound
    gains = AdaptiveGains(sliding_gain=10.0, kd=5.0, gamma=tuple(gamma), theta_lower=tuple(lower),
                          theta_upper=tuple(upper), projection_radius=None)
    controller = AdaptiveComputedTorqueController(iiwa, context, gains, period_s=TC)
    simulator = Simulator(controller, _fixed(controller, x, desired))
    simulator.AdvanceTo(0.5 * TC)  # exactly one periodic update, at t = 0
    estimate = controller.get_parameter_estimate_output_port().Eval(simulator.get_context())
    expected = free.copy()
    expected[k] = bound
    assert np.count_nonzero(np.abs(free - theta0) > 1e-9) > 30
    np.testing.assert_allclose(estimate, expected, rtol=0, atol=1e-12)


def _loop(nominal, nominal_context, gains, duration, offset=0.0):
    config = SinusoidalTrajectoryConfig.iiwa_default()
    builder = DiagramBuilder()
    plant = builder.AddSystem(iiwa_plant(TC))
    trajectory = builder.AddSystem(SinusoidalTrajectory(config))
    controller = builder.AddSystem(AdaptiveComputedTorqueController(nominal, nominal_context, gains, period_s=TC))
    builder.Connect(plant.get_state_output_port(), controller.get_estimated_state_input_port())
    builder.Connect(trajectory.get_desired_state_output_port(), controller.get_desired_state_input_port())
    builder.Connect(controller.get_actuation_output_port(), plant.get_actuation_input_port())
    state_log = LogVectorOutput(plant.get_state_output_port(), builder, TC)
    theta_log = LogVectorOutput(controller.get_parameter_estimate_output_port(), builder, TC)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    root = simulator.get_mutable_context()
    q0, v0, _ = config.evaluate(0.0)
    plant.SetPositionsAndVelocities(plant.GetMyMutableContextFromRoot(root), np.concatenate((q0 + offset, v0)))
    simulator.AdvanceTo(duration)
    log = state_log.FindLog(root)
    desired = np.column_stack(config.evaluate(log.sample_times()))
    return log.data().T, desired, theta_log.FindLog(root).data().T


def _perturbed(iiwa, seed=0):
    context = signs_perturbed_context(iiwa, seed)
    iiwa.SetPositions(context, np.array([0.0, 0.7, 0.0, -1.2, 0.0, 0.6, 0.0]))
    return context


def test_closed_loop_adaptation_uses_the_state_that_acted(iiwa):
    gamma = 2.0
    gains = AdaptiveGains(sliding_gain=10.0, gamma=gamma, projection_radius=None)
    x, desired, theta = _loop(iiwa, _perturbed(iiwa), gains, 3.5 * TC, offset=0.02)
    assert x.shape[0] == 4
    for k in range(3):
        q, v, v_r, a_r, s = _references(x[k], desired[k], 10.0)
        expected = theta[k] - TC * gamma * (_independent_regressor(iiwa, q, v, v_r, a_r).T @ s)
        np.testing.assert_allclose(theta[k + 1], expected, rtol=0, atol=1e-12)
        q, v, v_r, a_r, s = _references(x[k + 1], desired[k], 10.0)  # the plant's next state: must not be used
        skewed = theta[k] - TC * gamma * (_independent_regressor(iiwa, q, v, v_r, a_r).T @ s)
        assert np.max(np.abs(theta[k + 1] - skewed)) > 1e-8


def test_closed_loop_with_perturbed_model_adaptation_reduces_the_error(iiwa):
    duration = 1.2
    errors = {}
    for gamma in (0.0, AdaptiveGains().gamma):
        x, desired, theta = _loop(iiwa, _perturbed(iiwa), AdaptiveGains(gamma=gamma), duration)
        window = slice(int(0.7 / TC), None)
        errors[gamma] = np.sqrt(np.mean((x[window, :N] - desired[window, :N]) ** 2, axis=0))
        assert np.all(np.isfinite(theta))
    assert np.max(errors[0.0]) > 0.005  # the 20 % wrong model leaves an error of mrad without adaptation
    adapted = errors[AdaptiveGains().gamma]
    assert np.linalg.norm(adapted) < 0.2 * np.linalg.norm(errors[0.0])
    assert np.max(adapted) < 0.2 * np.max(errors[0.0])


def test_bad_gains():
    cases = {
        "sliding_gain": ({"sliding_gain": -1.0}, {"sliding_gain": "10"}, {"sliding_gain": (1.0, np.nan)}),
        "kd": ({"kd": 0.0}, {"kd": [True]}),
        "gamma": ({"gamma": -0.1}, {"gamma": None}),
        "theta_lower": ({"theta_lower": (np.nan,)}, {"theta_lower": "low"}, {"theta_lower": ()}),
        "theta_upper": ({"theta_lower": (0.0, 1.0), "theta_upper": (1.0,)},
                        {"theta_lower": (0.0, 1.0), "theta_upper": (1.0, 0.5)}),
        "dead_zone": ({"dead_zone": -1e-3}, {"dead_zone": (0.0, np.inf)}, {"dead_zone": "auto"}),
        "leakage": ({"leakage": -0.1}, {"leakage": None}, {"leakage": np.nan}),
        "projection_radius": ({"projection_radius": -1.0}, {"projection_radius": "1"},
                              {"projection_radius": np.inf}),
    }
    for field, kwargs_list in cases.items():
        for kwargs in kwargs_list:
            with pytest.raises(ValueError, match=rf"^AdaptiveGains\.{field}: expected"):
                AdaptiveGains(**kwargs)
    unbounded = AdaptiveGains(theta_lower=(-np.inf,) * P, theta_upper=(np.inf,) * P)
    assert unbounded.as_arrays(N, P)[3][0] == -np.inf


def test_bad_controller_inputs(iiwa):
    with pytest.raises(ValueError, match=r"AdaptiveComputedTorqueController\.period_s: expected a finite number > 0"):
        AdaptiveComputedTorqueController(iiwa, period_s=0.0)
    with pytest.raises(ValueError, match=r"AdaptiveComputedTorqueController\.gains: expected a AdaptiveGains"):
        AdaptiveComputedTorqueController(iiwa, gains={"gamma": 1.0}, period_s=TC)
    with pytest.raises(ValueError, match=r"AdaptiveGains\.gamma: expected a scalar or 70 values"):
        AdaptiveComputedTorqueController(iiwa, gains=AdaptiveGains(gamma=(1.0, 2.0)), period_s=TC)
    with pytest.raises(ValueError, match=r"AdaptiveGains\.kd: expected a scalar or 7 values"):
        AdaptiveComputedTorqueController(iiwa, gains=AdaptiveGains(kd=(1.0, 2.0)), period_s=TC)
    with pytest.raises(ValueError, match="gains: expected theta bounds that contain the initial estimate"):
        AdaptiveComputedTorqueController(iiwa, gains=AdaptiveGains(theta_lower=(5.0,) * P), period_s=TC)
    with pytest.raises(ValueError, match=r"AdaptiveGains\.dead_zone: expected a scalar or 7 values"):
        AdaptiveComputedTorqueController(iiwa, gains=AdaptiveGains(dead_zone=(1.0, 2.0)), period_s=TC)
    with pytest.raises(ValueError, match=r"AdaptiveGains\.leakage: expected < 1/period_s = 1000 1/s"):
        AdaptiveComputedTorqueController(iiwa, gains=AdaptiveGains(leakage=1000.0), period_s=TC)
    with pytest.raises(ValueError, match=r"AdaptiveComputedTorqueController\.sensing: expected a SensingConfig"):
        AdaptiveComputedTorqueController(iiwa, period_s=TC, sensing={"encoder_bits": 20})
    with pytest.raises(ValueError, match=r"AdaptiveComputedTorqueController\.velocity_weights: expected None or"):
        AdaptiveComputedTorqueController(iiwa, period_s=TC, velocity_weights=(1.0, 1.0))
    with pytest.raises(ValueError, match=r"AdaptiveComputedTorqueController\.saturate: expected a bool"):
        AdaptiveComputedTorqueController(iiwa, period_s=TC, saturate=1)
    pendubot = pendubot_plant()
    with pytest.raises(ValueError, match="plant: expected a fully actuated plant"):
        AdaptiveComputedTorqueController(pendubot, period_s=TC)
    with pytest.raises(ValueError, match="plant_context: expected a Context of plant"):
        AdaptiveComputedTorqueController(iiwa, pendubot.CreateDefaultContext(), period_s=TC)
    with pytest.raises(ValueError, match="plant_context: expected a Context of plant"):
        AdaptiveComputedTorqueController(iiwa, "context", period_s=TC)


# ---------------------------------------------------------------------- robust modifications
def _one_step(controller, x, desired, steps=1):
    simulator = Simulator(controller, _fixed(controller, x, desired))
    simulator.AdvanceTo((steps - 0.5) * TC)  # ``steps`` periodic updates, at t = 0, Tc, ...
    return controller.get_parameter_estimate_output_port().Eval(simulator.get_context())


def test_dead_zone_freezes_theta_inside_the_band_and_passes_the_excess_outside(iiwa):
    context = signs_perturbed_context(iiwa, 3)
    x, desired = _random_inputs(5)
    _, _, _, _, s = _references(x, desired, 10.0)
    theta0 = AdaptiveComputedTorqueController(iiwa, context, period_s=TC).regressor.theta(context)
    inside = AdaptiveGains(sliding_gain=10.0, gamma=1.0, dead_zone=tuple(1.01 * np.abs(s)), projection_radius=None)
    np.testing.assert_array_equal(_one_step(AdaptiveComputedTorqueController(iiwa, context, inside, period_s=TC),
                                            x, desired), theta0)
    half = 0.5 * np.abs(s)
    half[::2] = 2.0 * np.abs(s[::2])  # joints 1, 3, 5, 7 inside the band, 2, 4, 6 half outside
    gains = AdaptiveGains(sliding_gain=10.0, gamma=1.0, dead_zone=tuple(half), projection_radius=None)
    controller = AdaptiveComputedTorqueController(iiwa, context, gains, period_s=TC)
    q, v, v_r, a_r, _ = _references(x, desired, 10.0)
    excess = np.where(np.abs(s) > half, s - np.sign(s) * half, 0.0)
    assert np.all(excess[::2] == 0.0) and np.all(excess[1::2] != 0.0)
    expected = theta0 - TC * (_independent_regressor(iiwa, q, v, v_r, a_r).T @ excess)
    np.testing.assert_allclose(_one_step(controller, x, desired), expected, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(controller.dead_zone, half)


def test_dead_zone_is_sized_from_the_encoder_and_the_noise_through_the_velocity_weights(iiwa):
    sliding = np.array([5.0, 6, 7, 8, 9, 10, 11])
    gains = AdaptiveGains(sliding_gain=tuple(sliding))
    assert np.all(AdaptiveComputedTorqueController(iiwa, gains=gains, period_s=TC).dead_zone == 0.0)  # ideal
    step, sigma = 2 * np.pi / 2**20, 1e-5
    sensing = SensingConfig(encoder_bits=20, noise_std=sigma)
    backward = AdaptiveComputedTorqueController(iiwa, gains=gains, period_s=TC, sensing=sensing)
    # s_k = (q_k − q_{k−1}) / Tc + Λ q_k + (terms without noise): weights (1/Tc + Λ, −1/Tc) on the position errors.
    l1 = (1 / TC + sliding) + 1 / TC
    l2 = np.sqrt((1 / TC + sliding) ** 2 + (1 / TC) ** 2)
    np.testing.assert_allclose(backward.dead_zone, 0.5 * step * l1 + 3.0 * sigma * l2, rtol=1e-12)
    c = causal_slope_weights(7, 2, TC)
    slope = AdaptiveComputedTorqueController(iiwa, gains=gains, period_s=TC, sensing=sensing, velocity_weights=c)
    for j in range(N):
        w = c.copy()
        w[0] += sliding[j]
        assert slope.dead_zone[j] == pytest.approx(0.5 * step * np.sum(np.abs(w)) + 3.0 * sigma * np.linalg.norm(w),
                                                   rel=1e-12)
    explicit = AdaptiveComputedTorqueController(iiwa, gains=AdaptiveGains(dead_zone=0.01), period_s=TC,
                                                sensing=sensing)
    np.testing.assert_array_equal(explicit.dead_zone, np.full(N, 0.01))


def test_leakage_pulls_theta_toward_the_nominal(iiwa):
    context = signs_perturbed_context(iiwa, 2)
    x, desired = _random_inputs(8)
    q, v, v_r, a_r, s = _references(x, desired, 10.0)
    sigma, gamma = 50.0, 0.5
    controller = AdaptiveComputedTorqueController(
        iiwa, context, AdaptiveGains(sliding_gain=10.0, gamma=gamma, leakage=sigma, projection_radius=None),
        period_s=TC)
    theta0 = controller.regressor.theta(context)
    drive = TC * gamma * (_independent_regressor(iiwa, q, v, v_r, a_r).T @ s)  # the inputs are fixed: Y, s constant
    theta1 = theta0 - drive  # θ̂₀ − θ̂₀ = 0: no leakage in the first step
    theta2 = theta1 - drive - TC * sigma * (theta1 - theta0)
    np.testing.assert_allclose(_one_step(controller, x, desired, steps=2), theta2, rtol=0, atol=1e-12)


def test_projection_box_around_the_nominal_in_each_bodys_scale(iiwa):
    context = signs_perturbed_context(iiwa, 1)
    radius = 0.5
    controller = AdaptiveComputedTorqueController(iiwa, context, AdaptiveGains(projection_radius=radius),
                                                  period_s=TC)
    lower, upper = controller.theta_bounds
    for k in range(7):
        spatial = iiwa.GetBodyByName(f"iiwa_link_{k + 1}").CalcSpatialInertiaInBodyFrame(context)
        m, inertia = spatial.get_mass(), spatial.CalcRotationalInertia().CopyToFullMatrix3()
        rho2 = np.trace(inertia) / (2.0 * m)
        theta = np.concatenate(([m], m * spatial.get_com(), np.diag(inertia),
                                (inertia[0, 1], inertia[0, 2], inertia[1, 2])))
        half = radius * np.concatenate(([m], np.full(3, m * np.sqrt(rho2)), np.full(6, m * rho2)))
        low = theta - half
        low[[0, 4, 5, 6]] = np.maximum(low[[0, 4, 5, 6]], 0.0)
        np.testing.assert_allclose(lower[10 * k:10 * k + 10], low, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(upper[10 * k:10 * k + 10], theta + half, rtol=1e-12, atol=1e-15)
    # The box and explicit bounds intersect; a step that leaves the box stops on it.
    bounded = AdaptiveComputedTorqueController(
        iiwa, context, AdaptiveGains(gamma=1e4, projection_radius=radius, theta_upper=tuple(upper - 0.1 * (
            upper - controller.regressor.theta(context)))), period_s=TC)
    new_lower, new_upper = bounded.theta_bounds
    np.testing.assert_array_equal(new_lower, lower)
    assert np.all(new_upper < upper)
    x, desired = _random_inputs(4)
    theta = _one_step(bounded, x, desired)
    assert np.all((new_lower <= theta) & (theta <= new_upper))
    assert np.count_nonzero((theta == new_lower) | (theta == new_upper)) > 20
    free = AdaptiveComputedTorqueController(iiwa, context, AdaptiveGains(projection_radius=None), period_s=TC)
    assert np.all(np.isinf(free.theta_bounds[0])) and np.all(np.isinf(free.theta_bounds[1]))


def test_closed_loop_with_a_20_bit_encoder_and_friction_does_not_diverge():
    """The plain law drifted here (link 7's Izz to 2.6e3 kg·m² in 0.5 s, final RMS 2 rad); the robust one tracks."""
    from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig, run_iiwa_comparison

    base = IiwaTrackingConfig(duration_s=4.0, sensing=SensingConfig(encoder_bits=20), friction=True)
    comparison = run_iiwa_comparison(base, ("nominal", "adaptive"))
    nominal, adaptive = (comparison.results[k].final_period_rms_error[:6] for k in ("nominal", "adaptive"))
    assert np.all(np.isfinite(adaptive)) and np.all(adaptive < 0.2 * nominal)
