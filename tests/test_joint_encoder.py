"""Tests of fl_drake.world.joint_encoder: quantisation, noise, delay, sample-and-hold, FD noise figures."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import BasicVector, DiagramBuilder, LeafSystem
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput
from scipy.stats import chi2

from fl_drake.config import EstimatorConfig, SensingConfig
from fl_drake.models import add_pendubot
from fl_drake.residual.finite_difference import FiniteDifferenceEstimator
from fl_drake.world.joint_encoder import JointEncoder


class _SineStateSource(LeafSystem):
    """Outputs a plant-like state (q(t), q̇(t)) with q_i(t) = a_i sin(w_i t + p_i)."""

    def __init__(self, amplitude, frequency, phase):
        super().__init__()
        self.a, self.w, self.p = (np.asarray(x, dtype=float) for x in (amplitude, frequency, phase))
        self.DeclareVectorOutputPort("state", 2 * self.a.size, self._calc)

    def q(self, t):
        return self.a * np.sin(self.w * np.asarray(t)[..., None] + self.p)

    def qddot(self, t):
        return -self.a * self.w**2 * np.sin(self.w * np.asarray(t)[..., None] + self.p)

    def _calc(self, context, output: BasicVector):
        t = context.get_time()
        output.SetFromVector(np.concatenate([self.q(t), self.a * self.w * np.cos(self.w * t + self.p)]))


def _eval_at(encoder, q, time, num_velocities=None):
    context = encoder.CreateDefaultContext()
    context.SetTime(time)
    nv = len(q) if num_velocities is None else num_velocities
    encoder.get_plant_state_input_port().FixValue(context, np.concatenate([q, np.zeros(nv)]))
    return encoder.get_measured_position_output_port().Eval(context)


def test_ideal_encoder_passes_positions_through():
    q = np.array([0.1, -2.3, 3.0])
    encoder = JointEncoder(3)
    np.testing.assert_array_equal(_eval_at(encoder, q, 0.0), q)
    assert encoder.get_measured_position_output_port().size() == 3
    assert encoder.get_plant_state_input_port().size() == 6
    assert encoder.HasDirectFeedthrough(
        encoder.get_plant_state_input_port().get_index(), encoder.get_measured_position_output_port().get_index()
    )


def test_positions_only_with_different_num_velocities():
    encoder = JointEncoder(2, num_velocities=5)
    assert encoder.get_plant_state_input_port().size() == 7
    np.testing.assert_array_equal(_eval_at(encoder, np.array([0.4, 0.5]), 0.0, num_velocities=5), [0.4, 0.5])


def test_quantisation_rounds_to_nearest_count():
    counts = 64
    step = 2 * math.pi / counts
    rng = np.random.default_rng(3)
    q = rng.uniform(-4.0, 4.0, size=7)
    measured = _eval_at(JointEncoder(7, SensingConfig(encoder_bits=6)), q, 0.0)
    expected = np.array([step * math.floor(x / step + 0.5) for x in q])
    np.testing.assert_allclose(measured, expected, atol=1e-15)
    assert np.all(np.abs(measured - q) <= step / 2 + 1e-15)
    np.testing.assert_allclose(measured / step, np.round(measured / step), atol=1e-9)
    assert SensingConfig(encoder_bits=6).counts_per_revolution == counts
    assert SensingConfig(encoder_bits=6).quantization_step == pytest.approx(step)
    assert SensingConfig().counts_per_revolution is None


def test_noise_statistics_and_seed_reproducibility():
    """Sample mean and variance of 4000 × 3 draws inside their exact 99.99 % bounds (normal mean, χ² variance)."""
    sigma = 1e-3
    encoder = JointEncoder(3, SensingConfig(noise_std=sigma), seed=7)
    q = np.array([0.2, -0.1, 1.0])
    errors = np.array([encoder.measure(q, k) - q for k in range(4000)])
    n = errors.size
    assert abs(errors.mean()) < 3.9 * sigma / math.sqrt(n)  # |z| < 3.9: 1e-4 two-sided
    ratio = (n - 1) * errors.var(ddof=1) / sigma**2
    assert chi2.ppf(5e-5, n - 1) < ratio < chi2.ppf(1 - 5e-5, n - 1)
    # Independent between steps and joints.
    assert abs(np.corrcoef(errors[1:, 0], errors[:-1, 0])[0, 1]) < 0.1
    assert abs(np.corrcoef(errors[:, 0], errors[:, 1])[0, 1]) < 0.1
    # The output port is the same deterministic function of (seed, k), anywhere within the step.
    period = encoder.period_s
    np.testing.assert_array_equal(_eval_at(encoder, q, 25 * period), encoder.measure(q, 25))
    np.testing.assert_array_equal(_eval_at(encoder, q, 25 * period), errors[25] + q)
    same = JointEncoder(3, SensingConfig(noise_std=sigma), seed=7)
    other = JointEncoder(3, SensingConfig(noise_std=sigma), seed=8)
    np.testing.assert_array_equal(_eval_at(same, q, 25 * period), encoder.measure(q, 25))
    np.testing.assert_array_equal(same.measure(q, 11), encoder.measure(q, 11))
    assert np.all(other.measure(q, 11) != encoder.measure(q, 11))
    assert np.all(encoder.measure(q, 12) != encoder.measure(q, 11))


def test_consecutive_steps_draw_independent_noise_on_every_joint():
    """7 joints (more than the 4 normals of one Philox block): step k + 1's noise of any joint is uncorrelated with
    step k's of any joint. 3000 steps: the sample correlation of independent normals has σ ≈ 1/√3000 ≈ 0.018, so
    every one of the 49 pairs stays below 0.1 (5.5σ). Overlapping streams (counters k and k + 1 in the same word)
    gave 0.94-0.95 for joints 1-3 at k + 1 against joints 5-7 at k."""
    encoder = JointEncoder(7, SensingConfig(noise_std=1.0), seed=3)
    noise = np.array([encoder.measure(np.zeros(7), k) for k in range(3000)])
    later, earlier = noise[1:], noise[:-1]
    correlation = np.corrcoef(later.T, earlier.T)[:7, 7:]  # [i, j]: joint i at k + 1 vs joint j at k
    assert np.abs(correlation).max() < 0.1, np.abs(correlation).max()
    same_step = np.corrcoef(noise.T) - np.eye(7)
    assert np.abs(same_step).max() < 0.1
    np.testing.assert_array_equal(encoder.measure(np.zeros(7), 1234), noise[1234])  # a function of (seed, k) only


def _simulate_source_encoder(config, duration, log_period=None, estimator_config=None, period=1e-3):
    builder = DiagramBuilder()
    source = builder.AddSystem(_SineStateSource([0.7, -0.4], [3.0, 5.0], [0.1, 1.0]))
    encoder = builder.AddSystem(JointEncoder(2, config, period_s=period))
    builder.Connect(source.get_output_port(), encoder.get_plant_state_input_port())
    logger = LogVectorOutput(encoder.get_measured_position_output_port(), builder, log_period or period)
    sample_logger = None
    if estimator_config is not None:
        estimator = builder.AddSystem(FiniteDifferenceEstimator(2, estimator_config, period_s=period))
        builder.Connect(encoder.get_measured_position_output_port(), estimator.get_measured_position_input_port())
        sample_logger = LogVectorOutput(estimator.get_sample_output_port(), builder, period)
    diagram = builder.Build()
    simulator = Simulator(diagram)
    simulator.AdvanceTo(duration)
    context = simulator.get_context()
    return source, logger.FindLog(context), None if sample_logger is None else sample_logger.FindLog(context)


def test_delay_of_k_samples_in_a_diagram():
    delay, period = 3, 1e-3
    source, log, _ = _simulate_source_encoder(SensingConfig(delay_s=delay * period), 0.04, period=period)
    steps = np.round(log.sample_times() / period).astype(int)
    assert steps[-1] == 40 and np.all(np.diff(steps) == 1)
    expected = source.q(np.maximum(steps - delay, 0) * period)
    np.testing.assert_allclose(log.data().T, expected, atol=1e-15)
    assert np.all(log.data()[:, delay + 1] != log.data()[:, delay])


def test_sample_and_hold_between_sampling_instants():
    """Logged every Tc/4, the measurement is the position at the last sampling instant t_k (held)."""
    period = 1e-3
    source, log, _ = _simulate_source_encoder(SensingConfig(), 0.01, log_period=period / 4, period=period)
    times = log.sample_times()
    held_steps = np.floor(times / period + 1e-6)
    np.testing.assert_allclose(log.data().T, source.q(held_steps * period), atol=1e-15)
    assert len(np.unique(log.data()[0])) == 11


def test_held_sample_with_plant_stepping_faster_than_the_encoder():
    """A discrete plant at Tc/4: the encoder output between samples is q(t_k), not the plant's current q."""
    period, substeps = 1e-3, 4
    builder = DiagramBuilder()
    plant = builder.AddSystem(MultibodyPlant(period / substeps))
    add_pendubot(plant)
    plant.Finalize()
    torque = builder.AddSystem(ConstantVectorSource([1.5]))
    encoder = builder.AddSystem(JointEncoder(2, SensingConfig(), period_s=period))
    builder.Connect(torque.get_output_port(), plant.get_actuation_input_port())
    builder.Connect(plant.get_state_output_port(), encoder.get_plant_state_input_port())
    state_log = LogVectorOutput(plant.get_state_output_port(), builder, period / substeps)
    measured_log = LogVectorOutput(encoder.get_measured_position_output_port(), builder, period / substeps)
    simulator = Simulator(builder.Build())
    plant.SetPositions(plant.GetMyMutableContextFromRoot(simulator.get_mutable_context()), [0.3, -0.2])
    simulator.AdvanceTo(0.02)
    q = state_log.FindLog(simulator.get_context()).data()[:2]
    measured = measured_log.FindLog(simulator.get_context()).data()
    assert q.shape[1] == 81
    for j in range(q.shape[1]):
        np.testing.assert_array_equal(measured[:, j], q[:, substeps * (j // substeps)])
    assert np.max(np.abs(np.diff(q[0]))) > 1e-5  # the plant does move between samples


def _variance_bounds(samples: int, excess_kurtosis: float, z: float = 4.0) -> tuple[float, float]:
    """Bounds on s²/σ² of ``samples`` independent draws: z standard errors of the sample variance.

    Var(s²) = σ⁴ (2 / (N − 1) + γ₂ / N) for excess kurtosis γ₂ (Gaussian: γ₂ = 0, the χ² law).
    """
    spread = z * math.sqrt(2.0 / (samples - 1) + excess_kurtosis / samples)
    return 1.0 - spread, 1.0 + spread


@pytest.mark.parametrize(("bits", "expected_sigma"), [(20, 4.24), (16, 67.8)])
def test_finite_difference_noise_of_quantisation(bits, expected_sigma):
    """σ_q̈ of the central second difference of a quantised smooth trajectory = Δ / (Tc² √2).

    Quantisation errors e_k ~ U(−Δ/2, Δ/2), independent (the trajectory moves many counts per step). The second
    difference a = (e_{k+1} − 2e_k + e_{k−1}) / Tc² has variance 6 Δ²/12 / Tc⁴ and, by the additivity of cumulants
    (κ₄(U) = −Δ⁴/120), excess kurtosis 18 κ₄(U) / (Δ²/2)² = −0.6. Every third sample (disjoint stencils, independent
    draws) gives N = 1332; the sample variance lies within 4 of its standard errors.
    """
    period = 1e-3
    config = SensingConfig(encoder_bits=bits)
    predicted = config.quantization_step / (period**2 * math.sqrt(2))
    assert predicted == pytest.approx(expected_sigma, rel=0.01)
    source, _, sample_log = _simulate_source_encoder(config, 2.0, estimator_config=EstimatorConfig())
    times = sample_log.sample_times()
    valid = times >= 2 * period - 1e-9
    qddot = sample_log.data()[4:6, valid].T
    error = (qddot - source.qddot(times[valid] - period))[::3]  # disjoint stencils
    # Without quantisation the central difference errs by ~ a w^4 Tc^2 / 12 < 1e-3 rad/s^2: negligible.
    samples = error.size
    assert abs(error.mean()) < 4.0 * predicted / math.sqrt(samples)
    low, high = _variance_bounds(samples, -0.6)
    assert low < np.mean(error**2) / predicted**2 < high


def test_savitzky_golay_reduces_quantisation_noise_as_its_weights_predict():
    """With a centred SG window the q̈ noise is ||c||₂ Δ / √12 (white quantisation error): 20 bit, w = 21.

    Disjoint windows (every 21st sample) are independent: N = 2 × 237 draws of a near-Gaussian sum (excess kurtosis
    −1.2 Σc⁴ / (Σc²)²), compared with 4 standard errors of the sample variance.
    """
    period = 1e-3
    config = SensingConfig(encoder_bits=20)
    estimator_config = EstimatorConfig(smoothing_window=21, polyorder=2)
    weights = FiniteDifferenceEstimator(2, estimator_config, period_s=period).sample_weights[2]
    predicted = np.linalg.norm(weights) * config.quantization_step / math.sqrt(12)
    assert predicted == pytest.approx(config.acceleration_noise_std(estimator_config, period), rel=1e-12)
    central = config.quantization_step / (period**2 * math.sqrt(2))
    assert predicted < central / 50
    source, _, sample_log = _simulate_source_encoder(config, 5.0, estimator_config=estimator_config)
    times = sample_log.sample_times()
    valid = times >= 20 * period - 1e-9
    error = (sample_log.data()[4:6, valid].T - source.qddot(times[valid] - estimator_config.lag * period))[::21]
    kurtosis = -1.2 * np.sum(weights**4) / np.sum(weights**2) ** 2
    low, high = _variance_bounds(error.size, kurtosis)
    assert low < np.mean(error**2) / predicted**2 < high


@pytest.mark.parametrize(
    ("make", "match"),
    [
        (lambda: SensingConfig(encoder_bits=3), "SensingConfig.encoder_bits"),
        (lambda: SensingConfig(encoder_bits=16.0), "SensingConfig.encoder_bits"),
        (lambda: SensingConfig(noise_std=-1e-6), "SensingConfig.noise_std"),
        (lambda: SensingConfig(delay_s="0"), "SensingConfig.delay_s"),
        (lambda: JointEncoder(2, SensingConfig(delay_s=1.5e-3), period_s=1e-3), "SensingConfig.delay_s"),
        (lambda: JointEncoder(2, period_s=0.0), "JointEncoder.period_s"),
        (lambda: JointEncoder(2, seed=-3), "JointEncoder.seed"),
        (lambda: JointEncoder(0), "JointEncoder.num_positions"),
        (lambda: JointEncoder(2, num_velocities=-1), "JointEncoder.num_velocities"),
        (lambda: JointEncoder(2, config=EstimatorConfig()), "JointEncoder.config"),
    ],
)
def test_bad_encoder_configuration(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_wrong_input_size_is_refused():
    encoder = JointEncoder(2)
    context = encoder.CreateDefaultContext()
    with pytest.raises(RuntimeError):
        encoder.get_plant_state_input_port().FixValue(context, np.zeros(3))
