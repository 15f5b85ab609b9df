"""Reuse of a learned GP: save → load gives identical predictions; a mismatched file is refused before the run."""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np
import pytest
from test_tracking_diagram import THREE_LINK_TRAJECTORY, add_three_link

from fl_drake.config.trajectory import SinusoidalTrajectoryConfig
from fl_drake.diagrams.tracking import build_tracking_diagram
from fl_drake.experiments.iiwa_reuse import other_task, run_iiwa_reuse
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig, run_iiwa_tracking
from fl_drake.learning import GPFileError, OnlineGaussianProcess
from fl_drake.reporting.iiwa import reuse_table


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    result = run_iiwa_tracking(IiwaTrackingConfig(duration_s=0.5))
    path = result.save_gp(tmp_path_factory.mktemp("gp") / "iiwa.npz")
    return result, path


def test_save_then_load_gives_identical_predictions(saved):
    result, path = saved
    loaded = OnlineGaussianProcess.load(path)
    queries = np.random.default_rng(0).normal(size=(5, 21)) * result.gp.input_scale
    np.testing.assert_array_equal(loaded.predict(queries), result.gp.predict(queries))
    assert OnlineGaussianProcess.read_metadata(path) == result.gp_metadata
    assert result.gp_metadata["robot"] == "iiwa7" and result.gp_metadata["period_s"] == 1e-3


def test_a_warm_run_starts_from_the_saved_dataset(saved):
    result, path = saved
    tracking = build_tracking_diagram(IiwaTrackingConfig(initial_gp=path))
    gp = tracking.gp(tracking.diagram.CreateDefaultContext())
    assert gp.n_samples == result.gp.n_samples == 200
    np.testing.assert_array_equal(gp.X, result.gp.X)


@pytest.mark.parametrize("change", ["input_layout", "period", "robot"])
def test_a_mismatched_file_is_refused_before_the_run_starts(saved, change, tmp_path):
    _, path = saved
    if change == "input_layout":
        config = IiwaTrackingConfig.paper(initial_gp=path)  # (q, q̇, q̈) instead of (q, q̇, u)
        match = "inputs"
    elif change == "period":
        config = IiwaTrackingConfig(period_s=2e-3, initial_gp=path)
        match = "period_s"
    else:
        config = IiwaTrackingConfig(trajectory=THREE_LINK_TRAJECTORY, model_builder=add_three_link,
                                    end_effector_frame="l2", initial_gp=path)
        match = "robot"
    start = time.perf_counter()
    with pytest.raises(GPFileError, match=match):
        run_iiwa_tracking(replace(config, duration_s=20.0))
    assert time.perf_counter() - start < 10.0  # refused at build time, not after a 20-s simulation


def test_a_damaged_file_is_refused(tmp_path):
    path = tmp_path / "broken.npz"
    path.write_bytes(b"not a zip archive")
    with pytest.raises(GPFileError, match="not an .npz archive"):
        build_tracking_diagram(IiwaTrackingConfig(initial_gp=path))
    with pytest.raises(GPFileError, match="no such file"):
        build_tracking_diagram(IiwaTrackingConfig(initial_gp=tmp_path / "missing.npz"))


def test_other_task_scales_amplitudes_and_period():
    task = other_task()
    default = SinusoidalTrajectoryConfig.iiwa_default()
    np.testing.assert_allclose(task.amplitude, 0.75 * np.asarray(default.amplitude))
    assert task.base_period_s == 5.0 and task.center == default.center and task.harmonic == default.harmonic


@pytest.mark.slow
def test_reuse_reports_warm_and_scratch(tmp_path):
    reuse = run_iiwa_reuse(IiwaTrackingConfig(duration_s=2.0), gp_path=tmp_path / "gp.npz")
    assert reuse.warm.config.initial_gp == tmp_path / "gp.npz" and reuse.scratch.config.initial_gp is None
    assert reuse.warm.config.trajectory == other_task()
    table = reuse_table(reuse)
    assert "| warm |" in table and "| scratch |" in table
    assert set(reuse.metrics()) == {"gp_path", "source", "warm", "scratch"}
