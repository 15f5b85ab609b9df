"""Tests of fl_drake.residual.finite_difference: formulas, exactness on quadratics, timing against a discrete plant."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import LogVectorOutput
from scipy.signal import savgol_filter

from fl_drake.config import EstimatorConfig
from fl_drake.config.sensing import acceleration_average_weights, causal_slope_weights, fir_weights
from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.residual.finite_difference import (
    FiniteDifferenceEstimator,
    check_velocity_weights,
    savgol_derivatives,
)
from fl_drake.world.joint_encoder import JointEncoder

_A = np.array([0.3, -1.2, 2.0])
_B = np.array([1.5, 0.25, -0.7])
_C = np.array([-2.0, 4.0, 0.5])


class _QuadraticSource(LeafSystem):
    """Outputs q(t) = a + b t + c t² (n = 3)."""

    def __init__(self):
        super().__init__()
        self.DeclareVectorOutputPort("position", 3, self._calc)

    def _calc(self, context, output: BasicVector):
        t = context.get_time()
        output.SetFromVector(_A + _B * t + _C * t**2)


def _quadratic(t):
    t = np.asarray(t)[..., None]
    return _A + _B * t + _C * t**2, _B + 2 * _C * t, 2 * _C + 0 * t


def test_central_differences_one_system():
    """Fixed history and input -> Eval -> the textbook stencils."""
    period = 2e-3
    estimator = FiniteDifferenceEstimator(2, period_s=period)
    context = estimator.CreateDefaultContext()
    q0, q1, q2 = np.array([0.1, 0.2]), np.array([0.13, 0.19]), np.array([0.18, 0.17])
    k = 10
    context.SetTime(k * period)
    # Held history after the update of step k - 1: index k - 1, 2 valid samples (q1 newest), then an unused slot.
    context.SetDiscreteState(np.concatenate([[k - 1, 2.0], q1, q0, [9.0, 9.0]]))
    estimator.get_measured_position_input_port().FixValue(context, q2)
    state = estimator.get_estimated_state_output_port().Eval(context)
    sample = estimator.get_sample_output_port().Eval(context)
    np.testing.assert_allclose(state, np.concatenate([q2, (q2 - q1) / period]), rtol=1e-14)
    np.testing.assert_allclose(sample[:2], q1, rtol=1e-14)
    np.testing.assert_allclose(sample[2:4], (q2 - q0) / (2 * period), rtol=1e-12)
    np.testing.assert_allclose(sample[4:], (q2 - 2 * q1 + q0) / period**2, rtol=1e-9)
    assert estimator.get_sample_valid_output_port().Eval(context)[0] == 1.0
    assert estimator.lag == 1
    for port in (estimator.get_estimated_state_output_port(), estimator.get_sample_output_port()):
        assert estimator.HasDirectFeedthrough(
            estimator.get_measured_position_input_port().get_index(), port.get_index()
        )
    # Only one stored sample: no full stencil yet.
    context.SetDiscreteState(np.concatenate([[k - 1, 1.0], q1, np.zeros(4)]))
    assert estimator.get_sample_valid_output_port().Eval(context)[0] == 0.0
    np.testing.assert_array_equal(estimator.get_sample_output_port().Eval(context), np.zeros(6))
    # After the estimator's own update at t_k (stored index k) the stored window is used, not the input.
    context.SetDiscreteState(np.concatenate([[k, 3.0], q2, q1, q0]))
    estimator.get_measured_position_input_port().FixValue(context, np.array([5.0, 5.0]))
    np.testing.assert_allclose(estimator.get_sample_output_port().Eval(context), sample, rtol=1e-12)


def test_the_tick_memo_answers_only_for_the_same_inputs():
    # the tick's memo is keyed by everything its result depends on. Each FixValue / SetDiscreteState invalidates
    # Drake's cache, so every read below goes through the memo: the same measurement again (a hit), a new one in
    # the same context, the same tick after the system's own update (the stored window, the input unread), and
    # another context in turn each get the stencil of their own values
    period = 2e-3
    estimator = FiniteDifferenceEstimator(2, period_s=period)
    port = estimator.get_measured_position_input_port()
    contexts = [estimator.CreateDefaultContext() for _ in range(2)]
    histories = [(np.array([0.1, 0.2]), np.array([0.13, 0.19])), (np.array([-0.4, 1.0]), np.array([-0.2, 0.7]))]
    k = 7
    for context, (q0, q1) in zip(contexts, histories, strict=True):
        context.SetTime(k * period)
        context.SetDiscreteState(np.concatenate([[k - 1, 2.0], q1, q0, [0.0, 0.0]]))

    def check(i, q2, measured=None):
        context, (q0, q1) = contexts[i], histories[i]
        port.FixValue(context, q2 if measured is None else measured)
        np.testing.assert_allclose(estimator.get_sample_output_port().Eval(context)[2:4], (q2 - q0) / (2 * period),
                                   rtol=1e-12)
        np.testing.assert_allclose(estimator.get_estimated_state_output_port().Eval(context),
                                   np.concatenate([q2, (q2 - q1) / period]), rtol=1e-12)

    a, b = np.array([0.18, 0.17]), np.array([0.3, -0.1])
    check(0, a)
    check(0, a)                                            # the memo's hit
    check(0, b)                                            # a new measurement, same tick and memory
    # context 0's update at t_k stores b: the memory [k, 3, b, q1, q0]; the input is no longer read
    contexts[0].SetDiscreteState(np.concatenate([[k, 3.0], b, histories[0][1], histories[0][0]]))
    check(0, b, measured=np.array([5.0, 5.0]))
    check(1, b)                                            # the other context, its own history
    check(0, b, measured=np.array([-5.0, 5.0]))


def test_backward_sample_velocity_one_system():
    period = 1e-3
    estimator = FiniteDifferenceEstimator(1, EstimatorConfig(sample_velocity="backward"), period_s=period)
    context = estimator.CreateDefaultContext()
    context.SetTime(5 * period)
    context.SetDiscreteState([4.0, 2.0, 0.21, 0.2, 0.0])
    estimator.get_measured_position_input_port().FixValue(context, [0.23])
    np.testing.assert_allclose(estimator.get_sample_output_port().Eval(context)[1], (0.21 - 0.2) / period, rtol=1e-10)


def test_savgol_weights_match_scipy_filter():
    """The sample's FIR weights give scipy's centred savgol_filter at the window centre."""
    period, window, polyorder = 1e-3, 9, 3
    estimator = FiniteDifferenceEstimator(1, EstimatorConfig(window, polyorder), period_s=period)
    assert estimator.lag == 4
    rng = np.random.default_rng(0)
    x = rng.standard_normal(window)  # oldest first
    for deriv in range(3):
        reference = savgol_filter(x, window, polyorder, deriv=deriv, delta=period, mode="interp")[window // 2]
        np.testing.assert_allclose(estimator.sample_weights[deriv] @ x[::-1], reference, rtol=1e-9, atol=1e-9)


def _simulate_quadratic(config, period, duration):
    builder = DiagramBuilder()
    source = builder.AddSystem(_QuadraticSource())
    estimator = builder.AddSystem(FiniteDifferenceEstimator(3, config, period_s=period))
    builder.Connect(source.get_output_port(), estimator.get_measured_position_input_port())
    logs = {
        name: LogVectorOutput(port, builder, period)
        for name, port in (
            ("state", estimator.get_estimated_state_output_port()),
            ("sample", estimator.get_sample_output_port()),
            ("valid", estimator.get_sample_valid_output_port()),
        )
    }
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    logs = {name: logger.FindLog(context) for name, logger in logs.items()}
    # The final state, read by Eval after AdvanceTo, must agree with the last logged sample.
    final = estimator.get_sample_output_port().Eval(estimator.GetMyContextFromRoot(context))
    np.testing.assert_array_equal(final, logs["sample"].data()[:, -1])
    return estimator, logs


@pytest.mark.parametrize(
    ("window", "polyorder", "sample_velocity"),
    [
        (None, 2, "central"),
        (None, 2, "backward"),
        (5, 2, "central"),
        (7, 2, "central"),
        (9, 3, "central"),
        (7, 4, "backward"),
    ],
)
def test_exact_on_quadratic_trajectories(window, polyorder, sample_velocity):
    """q(t) = a + b t + c t² through a Diagram: every logged sample is (q, q̇, q̈)(t_{k - lag}) to 1e-9."""
    period = 1e-2
    config = EstimatorConfig(smoothing_window=window, polyorder=polyorder, sample_velocity=sample_velocity)
    estimator, logs = _simulate_quadratic(config, period, 0.3)
    times = logs["sample"].sample_times()
    steps = np.round(times / period).astype(int)
    assert steps[-1] == 30 and np.all(np.diff(steps) == 1)
    history = config.history_length
    valid = logs["valid"].data()[0]
    np.testing.assert_array_equal(valid, (steps >= history - 1).astype(float))
    full = steps >= history - 1
    q, qdot, qddot = _quadratic((steps[full] - estimator.lag) * period)
    if sample_velocity == "backward":
        qdot = qdot - 0.5 * period * qddot
    sample = logs["sample"].data()[:, full].T
    np.testing.assert_allclose(sample[:, :3], q, atol=1e-9, rtol=0)
    np.testing.assert_allclose(sample[:, 3:6], qdot, atol=1e-9, rtol=0)
    np.testing.assert_allclose(sample[:, 6:], qddot, atol=1e-9, rtol=0)
    np.testing.assert_array_equal(logs["sample"].data()[:, ~full], 0.0)
    # Estimated state: q_k and the backward difference, exactly b + c (2 t_k - Tc) for a quadratic.
    t = steps[1:] * period
    state = logs["state"].data()[:, 1:].T
    np.testing.assert_allclose(state[:, :3], _quadratic(t)[0], atol=1e-12, rtol=0)
    np.testing.assert_allclose(state[:, 3:], _B + _C * (2 * t[:, None] - period), atol=1e-9, rtol=0)
    np.testing.assert_array_equal(logs["state"].data()[3:, 0], 0.0)


def test_a_causal_velocity_filter_is_exact_on_quadratics_once_its_window_is_full():
    """Quadratic least-squares slope over 7 samples at the newest one: q̇(t_k) = b + 2 c t_k exactly (the backward
    difference, b + c (2 t_k − Tc), before 7 samples exist); the sample of the 3-point stencil is unchanged."""
    period = 1e-2
    weights = causal_slope_weights(7, 2, period)
    estimator = FiniteDifferenceEstimator(3, EstimatorConfig(), period_s=period, velocity_weights=weights)
    np.testing.assert_array_equal(estimator.velocity_weights, weights)
    builder = DiagramBuilder()
    source = builder.AddSystem(_QuadraticSource())
    builder.AddSystem(estimator)
    builder.Connect(source.get_output_port(), estimator.get_measured_position_input_port())
    state_log = LogVectorOutput(estimator.get_estimated_state_output_port(), builder, period)
    sample_log = LogVectorOutput(estimator.get_sample_output_port(), builder, period)
    simulator = Simulator(builder.Build())
    simulator.AdvanceTo(0.2)
    context = simulator.get_context()
    steps = np.round(state_log.FindLog(context).sample_times() / period).astype(int)
    state = state_log.FindLog(context).data().T
    t = steps[:, None] * period
    full = steps >= 6
    np.testing.assert_allclose(state[full, 3:], _B + 2 * _C * t[full], atol=1e-9, rtol=0)
    early = (steps >= 1) & ~full
    np.testing.assert_allclose(state[early, 3:], _B + _C * (2 * t[early] - period), atol=1e-9, rtol=0)
    q, qdot, qddot = _quadratic((steps[steps >= 2] - 1) * period)
    np.testing.assert_allclose(sample_log.FindLog(context).data().T[steps >= 2], np.hstack([q, qdot, qddot]),
                               atol=1e-8, rtol=0)


@pytest.mark.parametrize("weights", [None, (5, 1), (7, 2)])
def test_velocity_lag_is_the_time_the_estimate_belongs_to(weights):
    """On q(t) = b t + c t² the estimate at t_k equals q̇(t_k − δ) = b + 2c (t_k − δ): δ = Tc/2 for the backward
    difference, (w − 1) Tc/2 for a least-squares line over w samples, and the same δ from the weights' formula."""
    period = 2e-3
    c = None if weights is None else causal_slope_weights(*weights, period)
    estimator = FiniteDifferenceEstimator(1, EstimatorConfig(), period_s=period, velocity_weights=c)
    w = estimator.velocity_weights
    t_k = 0.37
    estimate = w @ np.array([_B[0] * t + _C[0] * t**2 for t in t_k - period * np.arange(w.size)])
    assert estimate == pytest.approx(_B[0] + 2 * _C[0] * (t_k - estimator.velocity_lag_s), rel=1e-9)
    if weights is None or weights[1] == 1:
        window = 2 if weights is None else weights[0]
        assert estimator.velocity_lag_s == pytest.approx((window - 1) * period / 2, rel=1e-9)


@pytest.mark.parametrize(("window", "degree"), [(2, 1), (5, 1), (9, 2), (12, 3)])
def test_causal_slope_weights_differentiate_polynomials_of_their_degree(window, degree):
    """Σ c_i p(−i Tc) = p'(0) for every polynomial p of degree <= ``degree``; the backward difference for (2, 1)."""
    period = 2e-3
    c = causal_slope_weights(window, degree, period)
    times = -period * np.arange(window)
    for power in range(degree + 1):
        assert c @ times**power == pytest.approx(1.0 if power == 1 else 0.0, abs=1e-9 / period)
    if (window, degree) == (2, 1):
        np.testing.assert_allclose(c, [1 / period, -1 / period], rtol=1e-12)
    assert c @ times ** (degree + 1) != pytest.approx(0.0, abs=1e-12)  # not exact one degree higher


@pytest.mark.parametrize("weights", [[1.0], [1.0, 1.0], [1e3, -2e3], [np.nan, 1.0], "ab"])
def test_bad_velocity_weights_are_refused(weights):
    with pytest.raises(ValueError, match=r"^FiniteDifferenceEstimator\.velocity_weights: expected None or >= 2"):
        check_velocity_weights("FiniteDifferenceEstimator", weights, 1e-3)
    with pytest.raises(ValueError, match=r"causal_slope_weights\.window"):
        causal_slope_weights(2, 2, 1e-3)


class _FeedbackTorque(LeafSystem):
    """A direct-feedthrough torque of the estimated state: τ = 1 + 0.8 sin(3 q1) - 0.3 q̇1 + 0.2 q̇2 [N·m]."""

    def __init__(self):
        super().__init__()
        self.estimated_state = self.DeclareVectorInputPort("estimated_state", 4)
        self.torque = self.DeclareVectorOutputPort("torque", 1, self._calc)

    @staticmethod
    def law(x):
        return np.array([1.0 + 0.8 * np.sin(3.0 * x[0]) - 0.3 * x[2] + 0.2 * x[3]])

    def _calc(self, context, output: BasicVector):
        output.SetFromVector(self.law(self.estimated_state.Eval(context)))


@pytest.mark.parametrize("sampled_output_ports", [True, False])
def test_sample_is_the_acceleration_the_discrete_plant_realised(sampled_output_ports):
    """Timing proof: plant (discrete, time_step = Tc) -> encoder -> estimator -> feedthrough torque -> plant.

    Reading: VectorLogSinks at period Tc publish at t_k *before* the updates at t_k, so the logged plant state at t_k
    is x_k = (q_k, v_k) and the logged torque is τ_k, the one the plant's update at t_k applies over step k. The
    encoder and estimator outputs are the same before and after the updates at t_k (held with their step index), so
    the logged sample at t_k is what any system reads at t_k. Their periodic updates are *unrestricted* updates:
    a discrete MultibodyPlant with sampled output ports (Drake's default) steps by an unrestricted update too, and
    Drake applies unrestricted updates before discrete ones, so a *discrete* update at t_k would already see x_{k+1}.

    Which acceleration the solver realises: MultibodyPlant's discrete solver treats joint damping D implicitly,
    ``(M + Tc D)(v_{k+1} - v_k) / Tc = τ_k + g - C v_k - D v_k`` with M, C, g at x_k, and then
    ``q_{k+1} = q_k + Tc v_{k+1}``. So the central second difference at t_k, ``(q_k - 2 q_{k-1} + q_{k-2}) / Tc²``,
    is exactly ``(v_k - v_{k-1}) / Tc`` -- the acceleration of step k - 1 under τ_{k-1}. It differs from the explicit
    ``M⁻¹(τ - n)`` by ~Tc·M⁻¹D·a (checked below to be far above the tolerance, so the test can tell them apart).
    """
    period = 1e-3
    params = PendubotParameters(b1=0.05, b2=0.08)
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(period))
    add_pendubot(plant, params)
    plant.SetUseSampledOutputPorts(sampled_output_ports)
    plant.Finalize()
    encoder = builder.AddSystem(JointEncoder(2))
    estimator = builder.AddSystem(FiniteDifferenceEstimator(2, EstimatorConfig(sample_velocity="backward")))
    controller = builder.AddSystem(_FeedbackTorque())
    builder.Connect(plant.get_state_output_port(), encoder.get_plant_state_input_port())
    builder.Connect(encoder.get_measured_position_output_port(), estimator.get_measured_position_input_port())
    builder.Connect(estimator.get_estimated_state_output_port(), controller.estimated_state)
    builder.Connect(controller.torque, plant.get_actuation_input_port())
    loggers = [
        LogVectorOutput(port, builder, period)
        for port in (
            plant.get_state_output_port(),
            estimator.get_sample_output_port(),
            estimator.get_estimated_state_output_port(),
            controller.torque,
        )
    ]
    simulator = Simulator(builder.Build())
    plant_context = plant.GetMyMutableContextFromRoot(simulator.get_mutable_context())
    plant.SetPositions(plant_context, [0.3, -0.2])
    plant.SetVelocities(plant_context, [0.1, 0.5])
    simulator.AdvanceTo(0.2)
    x, sample, estimate, torque = (logger.FindLog(simulator.get_context()).data() for logger in loggers)
    steps = x.shape[1]
    assert steps == 201
    # The controller sees (q_k, v_k) of the plant at t_k (v from k = 1 on: one sample has no velocity).
    np.testing.assert_allclose(estimate[:, 1:], x[:, 1:], atol=1e-9, rtol=0)
    np.testing.assert_allclose(torque[0], [_FeedbackTorque.law(e)[0] for e in estimate.T], atol=1e-12)
    # Acceleration the plant produced over step j: from the logged true state.
    v = x[2:]
    realised = (v[:, 1:] - v[:, :-1]) / period  # column j = step j
    # The sample logged at t_k is of step k - 1.
    np.testing.assert_allclose(sample[4:, 2:], realised[:, 1:], atol=1e-8, rtol=0)
    np.testing.assert_allclose(sample[:2, 2:], x[:2, 1:-1], atol=1e-12, rtol=0)
    np.testing.assert_allclose(sample[2:4, 2:], x[2:, 1:-1], atol=1e-9, rtol=0)
    # Independently, from the plant's dynamics at the sample's own state and the torque applied in that step.
    context = plant.CreateDefaultContext()
    damping = np.diag([params.b1, params.b2])
    worst_implicit, smallest_explicit_gap = 0.0, np.inf
    for k in range(2, steps, 7):
        j = k - 1
        plant.SetPositionsAndVelocities(context, x[:, j])
        mass = plant.CalcMassMatrix(context)
        rhs = np.array([torque[0, j], 0.0]) - plant.CalcBiasTerm(context) + plant.CalcGravityGeneralizedForces(context)
        rhs -= damping @ x[2:, j]
        implicit = np.linalg.solve(mass + period * damping, rhs)
        explicit = np.linalg.solve(mass, rhs)
        worst_implicit = max(worst_implicit, np.max(np.abs(sample[4:, k] - implicit)))
        smallest_explicit_gap = min(smallest_explicit_gap, np.max(np.abs(sample[4:, k] - explicit)))
    assert worst_implicit < 1e-8
    assert smallest_explicit_gap > 1e-5


def test_savgol_derivatives_offline():
    period, window, polyorder = 1e-2, 7, 2
    t = np.arange(40) * period
    q, qdot, qddot = _quadratic(t)
    smoothed = savgol_derivatives(q, period, window, polyorder)
    for estimate, exact in zip(smoothed, (q, qdot, qddot), strict=True):
        np.testing.assert_allclose(estimate, exact, atol=1e-9, rtol=0)  # ends included (mode="interp")
    # The interior agrees with the online estimator's SG sample; noise is reduced relative to central differences.
    rng = np.random.default_rng(1)
    period = 1e-3
    t = np.arange(400) * period
    noisy = np.sin(2 * t)[:, None] + 1e-5 * rng.standard_normal((400, 1))
    _, _, acc = savgol_derivatives(noisy, period, 21, 2)
    central = (noisy[2:] - 2 * noisy[1:-1] + noisy[:-2]) / period**2
    truth = -4 * np.sin(2 * t)[:, None]
    assert np.std(acc[10:-10] - truth[10:-10]) < 0.1 * np.std(central - truth[1:-1])
    weights = FiniteDifferenceEstimator(1, EstimatorConfig(smoothing_window=21), period_s=period).sample_weights
    np.testing.assert_allclose(weights[2] @ noisy[30:51][::-1, 0], acc[40, 0], rtol=1e-9)
    one_d = savgol_derivatives(noisy[:, 0], period, 21, 2)
    np.testing.assert_allclose(one_d[2], acc[:, 0], rtol=1e-12)


def test_acceleration_is_a_weighted_average_of_the_step_accelerations():
    """q̈_FIR = Σ w_i a_i with a_i the second difference of step k − i; Σ w = 1; SG w = 5 gives (2, 3, 2) / 7.

    The SG second-derivative weights of a 5-sample quadratic fit are (2, −1, −2, −1, 2) / (7 h²) (Savitzky & Golay
    1964, table I); written on second differences they are (2, 3, 2) / 7.
    """
    period = 1e-3
    np.testing.assert_allclose(acceleration_average_weights(EstimatorConfig(smoothing_window=5), period),
                               [2 / 7, 3 / 7, 2 / 7], rtol=1e-12)
    np.testing.assert_allclose(acceleration_average_weights(EstimatorConfig(), period), [1.0], rtol=1e-12)
    rng = np.random.default_rng(3)
    for window, polyorder in ((11, 2), (21, 2), (9, 4)):
        config = EstimatorConfig(smoothing_window=window, polyorder=polyorder)
        w = acceleration_average_weights(config, period)
        assert w.shape == (window - 2,) and abs(w.sum() - 1.0) < 1e-12
        q = rng.standard_normal(window)  # newest first
        steps = (q[:-2] - 2.0 * q[1:-1] + q[2:]) / period**2  # a_i, i = 1 .. H - 2
        np.testing.assert_allclose(w @ steps, fir_weights(config, period)[2] @ q, rtol=1e-9)


def test_bad_estimator_configuration():
    with pytest.raises(ValueError, match="FiniteDifferenceEstimator.period_s"):
        FiniteDifferenceEstimator(2, period_s=0.0)
    with pytest.raises(ValueError, match="EstimatorConfig.smoothing_window"):
        EstimatorConfig(smoothing_window=6)
    with pytest.raises(ValueError, match="EstimatorConfig.smoothing_window"):
        EstimatorConfig(smoothing_window=3)
    with pytest.raises(ValueError, match="EstimatorConfig.polyorder"):
        EstimatorConfig(smoothing_window=5, polyorder=5)
    with pytest.raises(ValueError, match="EstimatorConfig.polyorder"):
        EstimatorConfig(smoothing_window=5, polyorder=1)
    with pytest.raises(ValueError, match="EstimatorConfig.sample_velocity"):
        EstimatorConfig(sample_velocity="forward")
    with pytest.raises(ValueError, match="FiniteDifferenceEstimator.num_positions"):
        FiniteDifferenceEstimator(0)
    with pytest.raises(ValueError, match="FiniteDifferenceEstimator.config"):
        FiniteDifferenceEstimator(2, config={"period_s": 1e-3})
    q = np.zeros((20, 2))
    with pytest.raises(ValueError, match="period_s"):
        savgol_derivatives(q, -1e-3, 5, 2)
    with pytest.raises(ValueError, match="savgol_derivatives.window"):
        savgol_derivatives(q, 1e-3, 4, 2)
    with pytest.raises(ValueError, match="polyorder"):
        savgol_derivatives(q, 1e-3, 5, 7)
    with pytest.raises(ValueError, match="q: expected"):
        savgol_derivatives(np.zeros((4, 2)), 1e-3, 5, 2)
    with pytest.raises(ValueError, match="q: expected"):
        savgol_derivatives(np.zeros((20, 2, 2)), 1e-3, 5, 2)
