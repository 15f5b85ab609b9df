"""Closed loop on the iiwa: oracle at its floor, nominal ≥ 10× worse, learned close to the oracle; configs, CLI."""

from __future__ import annotations

import json
import pickle
from dataclasses import replace

import numpy as np
import pytest

from fl_drake.config import EstimatorConfig, ResidualLearningConfig, SensingConfig
from fl_drake.config.trajectory import SinusoidalTrajectoryConfig
from fl_drake.controller.feedback_linearization import FLGains
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig, run_iiwa_comparison, run_iiwa_tracking
from fl_drake.learning import GPConfig

MOVING = slice(0, 6)  # joints 1-6 move, joint 7 rests


@pytest.fixture(scope="module")
def comparison():
    return run_iiwa_comparison(IiwaTrackingConfig(duration_s=5.0), ("nominal", "learned", "oracle"))


@pytest.mark.slow
def test_oracle_tracks_to_its_discretisation_floor(comparison):
    oracle = comparison.results["oracle"]
    assert oracle.rms_error.max() < 1e-3
    assert oracle.perturbation is None and oracle.gp_samples == 0 and not oracle.eps.any()


@pytest.mark.slow
def test_nominal_is_at_least_ten_times_worse_than_the_oracle(comparison):
    nominal, oracle = comparison.results["nominal"], comparison.results["oracle"]
    assert np.all(nominal.rms_error[MOVING] >= 10.0 * oracle.rms_error[MOVING])


@pytest.mark.slow
def test_learned_reaches_the_oracle_within_a_factor_one_and_a_half_in_the_last_second(comparison):
    """Ideal encoder: the learned controller's error over 4-5 s is within 1.5× the oracle's (the FL law on the true
    model with the same sensing; measured 0.85-1.1), and hence far below the nominal's."""
    nominal, learned, oracle = (comparison.results[k] for k in ("nominal", "learned", "oracle"))
    to_oracle = learned.rms_error_over(4.0) / oracle.rms_error_over(4.0)
    assert np.all(to_oracle[MOVING] <= 1.5), to_oracle
    assert np.all(nominal.rms_error_over(4.0)[MOVING] >= 10.0 * learned.rms_error_over(4.0)[MOVING])
    assert learned.gp_samples == 200 and np.abs(learned.eps).max() > 1.0


@pytest.mark.slow
def test_result_contents(comparison):
    learned = comparison.results["learned"]
    n_samples = 5001
    assert learned.t.shape == (n_samples,) and learned.q.shape == learned.q_d.shape == (n_samples, 7)
    assert learned.tau.shape == learned.eps.shape == (n_samples, 7)
    assert learned.ee_desired.shape == learned.ee_actual.shape == (learned.ee_time.size, 3)
    np.testing.assert_allclose(learned.ee_desired[0], learned.ee_actual[0], atol=1e-12)  # starts on the path
    np.testing.assert_allclose(learned.final_period_rms_error, learned.rms_error_over(1.0))  # 4 s period
    assert learned.real_time_factor > 0 and learned.saturation_fraction == 0.0
    assert learned.recovery_time_s is None and learned.payload is None
    assert learned.config.estimator == EstimatorConfig() and learned.config.learning.gp is not None  # resolved
    metrics = comparison.metrics()
    json.dumps(metrics)
    assert set(metrics) >= {"nominal", "learned", "oracle", "nominal_over_learned", "learned_over_oracle"}
    assert metrics["learned"]["config"]["sensing"] == {"encoder_bits": None, "noise_std": 0.0, "delay_s": 0.0}
    np.testing.assert_allclose(comparison.ratio("nominal", "learned"),
                               comparison.results["nominal"].final_period_rms_error / learned.final_period_rms_error)


@pytest.mark.slow
def test_the_papers_configuration_learns_with_an_ideal_encoder(comparison):
    """X = (q, q̇, q̈) from central differences, queries at (q, q̇, u): within 1.5× the oracle after 4 s."""
    config = IiwaTrackingConfig.paper(duration_s=5.0)
    assert config.learning.acceleration_input == "measured" and config.learning.acceleration_scale == "common"
    learned = run_iiwa_tracking(config)
    oracle = comparison.results["oracle"]  # same task and (ideal) sensing
    to_oracle = learned.rms_error_over(4.0) / oracle.rms_error_over(4.0)
    assert np.all(to_oracle[MOVING] <= 1.5), to_oracle


@pytest.mark.slow
def test_a_stated_16_bit_encoder_alone_makes_learning_work():
    """Sensor-aware defaults: with only a 16-bit encoder stated, learned ≥ 20× better than nominal after 3 s, the
    issue's bar (measured 53-265; the old default, central differences and GP noise 1e-4, was up to 11× *worse*)."""
    config = IiwaTrackingConfig(sensing=SensingConfig(encoder_bits=16), duration_s=4.0)
    nominal = run_iiwa_tracking(replace(config, controller="nominal"))
    learned = run_iiwa_tracking(config)
    assert learned.config.estimator.smoothing_window is not None
    ratio = nominal.rms_error_over(3.0) / learned.rms_error_over(3.0)
    assert np.all(ratio[MOVING] >= 20.0), ratio


def test_presets_fields_and_overrides():
    paper = IiwaTrackingConfig.paper()
    assert paper.learning == ResidualLearningConfig(acceleration_input="measured", gp=GPConfig(noise_variance=1e-4))
    assert paper.estimator == EstimatorConfig() and paper.sensing == SensingConfig() and not paper.friction
    custom = IiwaTrackingConfig.paper(sensing=SensingConfig(encoder_bits=20), friction=True, seed=3,
                                      estimator=EstimatorConfig(21))
    assert (custom.sensing.encoder_bits, custom.friction, custom.seed, custom.estimator.smoothing_window) == (
        20, True, 3, 21)
    assert custom.learning.acceleration_input == "measured"
    with pytest.raises(ValueError, match="IiwaTrackingConfig.mismatch"):
        IiwaTrackingConfig.paper(mismatch=1.5)


def test_configs_pickle():
    config = IiwaTrackingConfig(sensing=SensingConfig(encoder_bits=20), friction=True, seed=3)
    assert pickle.loads(pickle.dumps(config)) == config


def test_progress_is_reported():
    seen = []
    run_iiwa_tracking(IiwaTrackingConfig(duration_s=1.5, controller="oracle"), progress=seen.append)
    assert seen == [pytest.approx(1.0 / 1.5), 1.0]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mismatch": 1.0}, "IiwaTrackingConfig.mismatch"),
        ({"mismatch": -0.01}, "IiwaTrackingConfig.mismatch"),
        ({"controller": "mpc"}, "IiwaTrackingConfig.controller"),
        ({"duration_s": 0.0}, "IiwaTrackingConfig.duration_s"),
        ({"duration_s": "20"}, "IiwaTrackingConfig.duration_s"),
        ({"period_s": -1e-3}, "IiwaTrackingConfig.period_s"),
        ({"sensing": 16}, "IiwaTrackingConfig.sensing"),
        ({"friction": "yes"}, "IiwaTrackingConfig.friction"),
        ({"gains": (100.0, 20.0)}, "IiwaTrackingConfig.gains"),
        ({"learning": {"capacity": 200}}, "IiwaTrackingConfig.learning"),
        ({"ee_stride": 0}, "IiwaTrackingConfig.ee_stride"),
        ({"trajectory": SinusoidalTrajectoryConfig((0.0,), (0.1,), (1,))}, "IiwaTrackingConfig.trajectory"),
    ],
)
def test_bad_config_raises(kwargs, match):
    with pytest.raises(ValueError, match=match):
        IiwaTrackingConfig(**kwargs)


def test_negative_gains_and_gains_of_the_wrong_dimension_raise():
    with pytest.raises(ValueError, match="FLGains.kp"):
        IiwaTrackingConfig(gains=FLGains(kp=-100.0))
    with pytest.raises(ValueError, match=r"FLGains\.kd: expected 7 values"):
        IiwaTrackingConfig(gains=FLGains(kd=(20.0,) * 6))
    with pytest.raises(ValueError, match="GPConfig.noise_variance"):
        IiwaTrackingConfig(learning=ResidualLearningConfig().with_gp(noise_variance=-1.0))


def test_unknown_controller_in_a_comparison_raises():
    with pytest.raises(ValueError, match="controllers: expected"):
        run_iiwa_comparison(IiwaTrackingConfig(duration_s=0.1), ("nominal", "mpc"))


@pytest.mark.slow
def test_figures_are_written_from_results(comparison, tmp_path):
    from fl_drake.plotting.iiwa import plot_fig2_analogue, plot_rms_bars

    fig2 = plot_fig2_analogue(comparison.results["nominal"], comparison.results["learned"], tmp_path / "a" / "f.png")
    bars = plot_rms_bars(comparison.results, tmp_path / "bars.png")
    for path in (fig2, bars):
        assert path.is_file() and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with pytest.raises(ValueError, match="joints: expected three joint numbers"):
        plot_fig2_analogue(comparison.results["nominal"], comparison.results["learned"], tmp_path / "x.png", (1, 8, 2))
    with pytest.raises(ValueError, match="nominal: expected a TrackingResult"):
        plot_fig2_analogue(None, comparison.results["learned"], tmp_path / "x.png")
