"""The sensor-aware rule of SensingConfig against its stated formulas, computed here independently."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import savgol_coeffs

from fl_drake.config import EstimatorConfig, SensingConfig
from fl_drake.config.sensing import FRICTION_NOISE_VARIANCE_FLOOR, NOISE_VARIANCE_FLOOR, RELATIVE_ACCELERATION_NOISE
from fl_drake.learning import GPConfig

TC = 1e-3
SCALE = math.pi**2  # the iiwa task's acceleration scale


def _sg_noise_gain(window: int) -> float:
    """‖c‖₂ of the SG second-derivative weights (polyorder 2) at Tc; central differences: √6 / Tc²."""
    if window is None:
        return math.sqrt(6.0) / TC**2
    return float(np.linalg.norm(savgol_coeffs(window, 2, deriv=2, delta=TC)))


@pytest.mark.parametrize("bits", [12, 16, 20, 22, 24])
def test_the_window_is_the_shortest_within_four_percent_of_the_acceleration_scale(bits):
    sensing = SensingConfig(encoder_bits=bits)
    sigma_m = 2 * math.pi / 2**bits / math.sqrt(12.0)
    assert sensing.measurement_std == pytest.approx(sigma_m, rel=1e-12)
    candidates = [None, *range(5, 102, 2)]
    chosen = next(w for w in candidates if _sg_noise_gain(w) * sigma_m <= RELATIVE_ACCELERATION_NOISE * SCALE)
    estimator = sensing.recommended_estimator(TC, SCALE)
    assert estimator == EstimatorConfig(smoothing_window=chosen, polyorder=2)
    sigma = _sg_noise_gain(chosen) * sigma_m
    assert sensing.acceleration_noise_std(estimator, TC) == pytest.approx(sigma, rel=1e-9)
    variance = max(NOISE_VARIANCE_FLOOR, (sigma / (2 * SCALE)) ** 2)
    gp = sensing.recommended_gp(estimator, TC, SCALE)
    assert gp.noise_variance == pytest.approx(variance, rel=1e-9)
    assert gp == GPConfig(noise_variance=gp.noise_variance)  # every other GP setting at its default


def test_documented_windows_of_the_iiwa_task():
    windows = {bits: SensingConfig(encoder_bits=bits).recommended_estimator(TC, SCALE).smoothing_window
               for bits in (12, 14, 16, 18, 20, 22, 24)}
    assert windows == {12: 63, 14: 37, 16: 21, 18: 13, 20: 7, 22: 5, 24: None}


def test_an_ideal_sensor_gets_central_differences_and_the_floor():
    sensing = SensingConfig()
    assert sensing.is_ideal and sensing.measurement_std == 0.0
    estimator = sensing.recommended_estimator(TC, SCALE)
    assert estimator == EstimatorConfig()
    assert NOISE_VARIANCE_FLOOR == 1e-5
    assert sensing.recommended_gp(estimator, TC, SCALE, GPConfig(capacity=50)) == GPConfig(capacity=50,
                                                                                         noise_variance=1e-5)


def test_stated_friction_raises_the_noise_floor_and_a_tracking_config_passes_it():
    from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig

    sensing = SensingConfig(encoder_bits=20)
    estimator = sensing.recommended_estimator(TC, SCALE)
    assert sensing.recommended_noise_variance(estimator, TC, SCALE, friction=True) == FRICTION_NOISE_VARIANCE_FLOOR
    assert IiwaTrackingConfig(sensing=sensing, friction=True).resolved().learning.gp.noise_variance == 1e-3
    assert IiwaTrackingConfig(friction=True).resolved().learning.gp.noise_variance == 1e-3
    assert IiwaTrackingConfig(sensing=sensing).resolved().learning.gp.noise_variance < 1e-3
    with pytest.raises(ValueError, match="SensingConfig.friction"):
        sensing.recommended_noise_variance(estimator, TC, SCALE, friction="yes")


def test_gaussian_noise_adds_to_quantisation():
    sensing = SensingConfig(encoder_bits=20, noise_std=1e-5)
    step = 2 * math.pi / 2**20
    assert sensing.measurement_std == pytest.approx(math.sqrt(step**2 / 12 + 1e-10), rel=1e-12)
    central = sensing.acceleration_noise_std(EstimatorConfig(), TC)
    assert central == pytest.approx(math.sqrt(6.0) * sensing.measurement_std / TC**2, rel=1e-12)


def test_delay_in_whole_periods():
    assert SensingConfig(delay_s=3e-3).delay_steps(1e-3) == 3
    with pytest.raises(ValueError, match="SensingConfig.delay_s"):
        SensingConfig(delay_s=2.5e-3).delay_steps(1e-3)


@pytest.mark.parametrize(("kwargs", "match"), [
    ({"encoder_bits": 3}, "SensingConfig.encoder_bits"),
    ({"encoder_bits": 20.0}, "SensingConfig.encoder_bits"),
    ({"noise_std": -1.0}, "SensingConfig.noise_std"),
    ({"noise_std": "0"}, "SensingConfig.noise_std"),
    ({"delay_s": -1e-3}, "SensingConfig.delay_s"),
])
def test_bad_sensing_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        SensingConfig(**kwargs)


def test_bad_rule_arguments_raise():
    with pytest.raises(ValueError, match="SensingConfig.acceleration_scale"):
        SensingConfig(encoder_bits=16).recommended_estimator(TC, 0.0)
    with pytest.raises(ValueError, match="fir_weights.period_s"):
        SensingConfig(encoder_bits=16).recommended_estimator(-TC, SCALE)
