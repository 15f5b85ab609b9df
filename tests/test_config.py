"""The shared configs: validation that names config and field, enums from strings, the sensor-aware rule."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from fl_drake.choices import AccelerationInput, Controller, SampleVelocity, values
from fl_drake.config import EstimatorConfig, ResidualLearningConfig, SensingConfig
from fl_drake.config.sensing import FRICTION_NOISE_VARIANCE_FLOOR, NOISE_VARIANCE_FLOOR, RELATIVE_ACCELERATION_NOISE
from fl_drake.learning import GPConfig


@pytest.mark.parametrize(("cls", "kwargs", "match"), [
    (SensingConfig, {"encoder_bits": "16"}, r"SensingConfig\.encoder_bits: expected None or an int in \[4, 32\], "
                                            r"received '16'"),
    (SensingConfig, {"encoder_bits": 2}, r"SensingConfig\.encoder_bits: .*received 2"),
    (SensingConfig, {"noise_std": -1e-3}, r"SensingConfig\.noise_std: expected a finite number >= 0 \[rad\]"),
    (SensingConfig, {"delay_s": "0.001"}, r"SensingConfig\.delay_s: .*received '0.001'"),
    (EstimatorConfig, {"smoothing_window": 20}, r"EstimatorConfig\.smoothing_window: expected None or an odd int"),
    (EstimatorConfig, {"smoothing_window": 5, "polyorder": 5}, r"EstimatorConfig\.polyorder: expected an int in "
                                                               r"\[2, 4\]"),
    (EstimatorConfig, {"sample_velocity": "forward"}, r"EstimatorConfig\.sample_velocity: expected one of "
                                                      r"\('central', 'backward'\)"),
    (ResidualLearningConfig, {"lengthscale_factor": "1"}, r"ResidualLearningConfig\.lengthscale_factor: expected a "
                                                          r"finite number > 0, received '1'"),
    (ResidualLearningConfig, {"acceleration_input": "q"}, r"ResidualLearningConfig\.acceleration_input"),
    (ResidualLearningConfig, {"gp": {"capacity": 5}}, r"ResidualLearningConfig\.gp: expected a GPConfig or None"),
    (ResidualLearningConfig, {"input_scale": (1.0, 0.0)}, r"ResidualLearningConfig\.input_scale"),
    (ResidualLearningConfig, {"lengthscale_bounds": (2.0, 1.0)}, r"ResidualLearningConfig\.lengthscale_bounds: "
                                                                 r"expected a pair \(low, high\)"),
])
def test_a_wrong_type_or_value_is_a_value_error_naming_config_and_field(cls, kwargs, match):
    with pytest.raises(ValueError, match=match):
        cls(**kwargs)


def test_plain_strings_become_enum_members():
    config = ResidualLearningConfig(acceleration_input="measured")
    assert config.acceleration_input is AccelerationInput.MEASURED and config.acceleration_input == "measured"
    assert EstimatorConfig(sample_velocity="backward").sample_velocity is SampleVelocity.BACKWARD
    assert values(Controller) == ("nominal", "learned", "oracle", "pd", "adaptive", "drake_idc")


def test_sensing_quantities_follow_from_the_stated_sensor():
    sensing = SensingConfig(encoder_bits=16, noise_std=1e-5)
    delta = 2 * math.pi / 2**16
    assert sensing.counts_per_revolution == 65536 and sensing.quantization_step == pytest.approx(delta)
    assert sensing.measurement_std == pytest.approx(math.sqrt(delta**2 / 12 + 1e-10))
    # central second difference of independent errors: variance (1 + 4 + 1) sigma_m^2 / Tc^4
    assert sensing.acceleration_noise_std(EstimatorConfig(), 1e-3) == pytest.approx(
        math.sqrt(6) * sensing.measurement_std / 1e-6)
    assert SensingConfig().is_ideal and not sensing.is_ideal
    assert SensingConfig(delay_s=0.003).delay_steps(1e-3) == 3
    with pytest.raises(ValueError, match=r"SensingConfig\.delay_s: expected a whole number of control periods"):
        SensingConfig(delay_s=0.0025).delay_steps(1e-3)


def test_savitzky_golay_noise_gain_matches_the_least_squares_formula():
    # For polyorder 2 the second-derivative weights are c_j = 30 (j² − (w²−1)/12) / (w (w²−1)(w²−4) h²),
    # j = −(w−1)/2 … (w−1)/2 (the least-squares parabola's curvature), so ||c||² = 720 / (w (w²−1)(w²−4) h⁴).
    sensing = SensingConfig(noise_std=1e-4)
    for w in (5, 11, 21):
        expected = 1e-4 * math.sqrt(720.0 / (w * (w**2 - 1) * (w**2 - 4))) / 1e-6
        got = sensing.acceleration_noise_std(EstimatorConfig(smoothing_window=w), 1e-3)
        assert got == pytest.approx(expected, rel=1e-9)


def test_the_rule_central_differences_for_ideal_sensors_and_the_shortest_quiet_window_otherwise():
    scale = 10.0
    ideal = SensingConfig()
    assert ideal.recommended_estimator(1e-3, scale) == EstimatorConfig()
    assert ideal.recommended_gp(EstimatorConfig(), 1e-3, scale).noise_variance == pytest.approx(NOISE_VARIANCE_FLOOR)
    assert ideal.recommended_gp(EstimatorConfig(), 1e-3, scale, friction=True).noise_variance == pytest.approx(
        FRICTION_NOISE_VARIANCE_FLOOR)
    windows = []
    for bits in (24, 20, 16, 12):
        sensing = SensingConfig(encoder_bits=bits)
        estimator = sensing.recommended_estimator(1e-3, scale)
        w = estimator.smoothing_window or 1  # None: central differences
        windows.append(w)
        target = RELATIVE_ACCELERATION_NOISE * scale
        assert sensing.acceleration_noise_std(estimator, 1e-3) <= target
        if w > 5:  # the next shorter window would be too noisy
            assert sensing.acceleration_noise_std(replace(estimator, smoothing_window=w - 2), 1e-3) > target
        gp = sensing.recommended_gp(estimator, 1e-3, scale, base=GPConfig(capacity=300))
        assert gp.capacity == 300 and gp.noise_variance >= NOISE_VARIANCE_FLOOR
        relative = sensing.acceleration_noise_std(estimator, 1e-3) / scale
        assert gp.noise_variance == pytest.approx(max(NOISE_VARIANCE_FLOOR, (relative / 2) ** 2))
    assert windows == sorted(windows)  # coarser encoders need longer windows


def test_residual_learning_with_gp_starts_from_the_default_gp():
    config = ResidualLearningConfig().with_gp(capacity=500)
    assert config.gp == GPConfig(capacity=500)
    assert config.with_gp(noise_variance=1e-2).gp == GPConfig(capacity=500, noise_variance=1e-2)
