"""Closed loop on the iiwa: oracle at its floor, nominal >= 10x worse, learned >= 5x better than nominal; configs."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from fl_drake.diagrams.tracking import LearnerOptions
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig, run_iiwa_comparison, run_iiwa_tracking
from fl_drake.systems.feedback_linearization import FLGains
from fl_drake.systems.trajectory_source import SinusoidalTrajectoryConfig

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
def test_learned_beats_nominal_five_times_over_the_last_second(comparison):
    nominal, learned = comparison.results["nominal"], comparison.results["learned"]
    ratio = nominal.rms_error_over(4.0) / learned.rms_error_over(4.0)
    assert np.all(ratio[MOVING] >= 5.0), ratio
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
    metrics = comparison.metrics()
    assert set(metrics) >= {"nominal", "learned", "oracle", "nominal_over_learned", "learned_over_oracle"}
    np.testing.assert_allclose(comparison.ratio("nominal", "learned"),
                               comparison.results["nominal"].final_period_rms_error / learned.final_period_rms_error)


@pytest.mark.slow
def test_the_papers_configuration_beats_nominal_five_times_with_an_ideal_encoder(comparison):
    """X = (q, q̇, q̈) from central differences, queries at (q, q̇, u): learns once the q̈ block has a common scale."""
    config = IiwaTrackingConfig.paper(duration_s=5.0)
    assert config.gp.acceleration_input == "measured" and config.gp.acceleration_scale == "common"
    learned = run_iiwa_tracking(config)
    nominal = comparison.results["nominal"]  # same task, mismatch, seed and (ideal) sensing
    ratio = nominal.rms_error_over(4.0) / learned.rms_error_over(4.0)
    assert np.all(ratio[MOVING] >= 5.0), ratio
    assert learned.gp_samples == 200 and np.abs(learned.eps).max() > 1.0


def test_paper_preset_fields_and_overrides():
    paper = IiwaTrackingConfig.paper()
    assert paper.gp == LearnerOptions(acceleration_input="measured", noise_variance=1e-4)
    assert paper.smoothing_window is None and paper.encoder_bits is None and not paper.friction
    ideal = IiwaTrackingConfig.recommended()
    assert paper == replace(ideal, gp=replace(ideal.gp, acceleration_input="measured"))  # differs only in the input
    assert ideal.gp.acceleration_input == "commanded"
    custom = IiwaTrackingConfig.paper(encoder_bits=20, friction=True, seed=3, smoothing_window=21)
    assert (custom.encoder_bits, custom.friction, custom.seed, custom.smoothing_window) == (20, True, 3, 21)
    assert custom.gp.acceleration_input == "measured"
    with pytest.raises(ValueError, match="IiwaTrackingConfig.mismatch"):
        IiwaTrackingConfig.paper(mismatch=1.5)


@pytest.mark.slow
def test_learning_survives_a_16_bit_encoder_with_the_recommended_options():
    config = IiwaTrackingConfig.recommended(encoder_bits=16, duration_s=4.0)
    assert config.smoothing_window == 21 and config.gp.noise_variance == 1e-2
    nominal = run_iiwa_tracking(IiwaTrackingConfig(encoder_bits=16, duration_s=4.0, controller="nominal"))
    learned = run_iiwa_tracking(config)
    ratio = nominal.rms_error_over(3.0) / learned.rms_error_over(3.0)
    assert np.all(ratio[MOVING] >= 3.0), ratio


def test_progress_is_reported():
    seen = []
    run_iiwa_tracking(IiwaTrackingConfig(duration_s=1.5, controller="oracle"), progress=seen.append)
    assert seen == [pytest.approx(1.0 / 1.5), 1.0]


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"mismatch": 1.0}, "IiwaTrackingConfig.mismatch"),
        ({"mismatch": -0.01}, "IiwaTrackingConfig.mismatch"),
        ({"controller": "adaptive"}, "IiwaTrackingConfig.controller"),
        ({"duration_s": 0.0}, "IiwaTrackingConfig.duration_s"),
        ({"control_period_s": -1e-3}, "IiwaTrackingConfig.control_period_s"),
        ({"encoder_bits": 0}, "IiwaTrackingConfig.encoder_bits"),
        ({"friction": "yes"}, "IiwaTrackingConfig.friction"),
        ({"gains": (100.0, 20.0)}, "IiwaTrackingConfig.gains"),
        ({"gp": {"capacity": 200}}, "IiwaTrackingConfig.gp"),
        ({"smoothing_window": 4}, "smoothing_window"),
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
    with pytest.raises(ValueError, match="LearnerOptions.noise_variance"):
        IiwaTrackingConfig(gp=LearnerOptions(noise_variance=-1.0))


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


def test_cli_writes_table_figures_and_metrics(tmp_path, capsys):
    import argparse
    import json

    from fl_drake.cli import iiwa

    parser = argparse.ArgumentParser()
    iiwa.add_parser(parser.add_subparsers(dest="command"))
    args = parser.parse_args(["iiwa", "--duration", "0.3", "--encoder-bits", "20", "--out", str(tmp_path)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "| nominal / learned |" in out and "| learned / oracle |" in out
    metrics = json.loads((tmp_path / "iiwa_metrics.json").read_text())
    assert metrics["config"]["encoder_bits"] == 20 and metrics["config"]["smoothing_window"] == 21
    assert len(metrics["learned"]["final_period_rms_error"]) == 7
    assert (tmp_path / "fig2_iiwa.png").is_file() and (tmp_path / "rms_bars_iiwa.png").is_file()


def test_cli_gp_input_flag_selects_the_acceleration_block(tmp_path, capsys):
    import argparse
    import json

    from fl_drake.cli import iiwa

    parser = argparse.ArgumentParser()
    iiwa.add_parser(parser.add_subparsers(dest="command"))
    assert parser.parse_args(["iiwa"]).gp_input == "commanded"
    args = parser.parse_args(["iiwa", "--duration", "0.2", "--gp-input", "measured", "--out", str(tmp_path)])
    assert args.func(args) == 0
    assert "| nominal / learned |" in capsys.readouterr().out
    gp = json.loads((tmp_path / "iiwa_metrics.json").read_text())["config"]["gp"]
    assert gp["acceleration_input"] == "measured" and gp["acceleration_scale"] == "common"
    with pytest.raises(SystemExit):
        parser.parse_args(["iiwa", "--gp-input", "q_ddot"])
