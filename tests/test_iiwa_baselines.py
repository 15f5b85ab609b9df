"""Baselines in the tracking builder (PD, Drake's IDC, Slotine–Li), the comparison tables and the robustness grid."""

from __future__ import annotations

import json
import pickle
from dataclasses import dataclass

import numpy as np
import pytest

from fl_drake.config.payload import Payload
from fl_drake.experiments.iiwa_baselines import BASELINES, baseline_config, run_iiwa_baselines
from fl_drake.experiments.iiwa_robustness import (
    CONDITIONS,
    iiwa_robustness_configs,
    iiwa_robustness_points,
    summarize_iiwa_robustness,
)
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig, run_iiwa_comparison
from fl_drake.reporting.iiwa import baselines_table, comparison_table, payload_table, robustness_table


@pytest.fixture(scope="module")
def short():
    return run_iiwa_comparison(IiwaTrackingConfig(duration_s=1.0),
                               ("nominal", "drake_idc", "adaptive", "pd", "oracle"))


def test_drake_idc_on_the_nominal_model_is_our_nominal_fl(short):
    """Same law (computed torque), same perturbed model, two implementations: the same trajectory to 1e-9 rad."""
    nominal, idc = short.results["nominal"], short.results["drake_idc"]
    np.testing.assert_allclose(idc.q, nominal.q, rtol=0, atol=1e-9)
    np.testing.assert_allclose(idc.tau, nominal.tau, rtol=0, atol=1e-6)


def test_pd_tracks_with_the_lag_of_a_controller_without_feedforward(short):
    """PD (no acceleration feedforward) errs by ~ q̈_d / K_P: more than 10× the FL oracle's floor on every joint."""
    pd, oracle = short.results["pd"], short.results["oracle"]
    assert np.all(pd.rms_error_over(0.5)[:6] > 10.0 * oracle.rms_error_over(0.5)[:6])


def test_slotine_li_with_the_true_model_and_no_adaptation_tracks_like_the_oracle():
    """Mismatch 0 and Γ = 0: Slotine–Li is a computed-torque law on the true model (its default sliding gain,
    Λ = 40 1/s), so after its start-up it tracks at least as well as the FL oracle (to a 2× margin)."""
    from fl_drake.controller.adaptive_computed_torque import AdaptiveGains

    base = IiwaTrackingConfig(duration_s=1.0, mismatch=0.0, adaptive_gains=AdaptiveGains(gamma=0.0))
    comparison = run_iiwa_comparison(base, ("adaptive", "oracle"))
    adaptive, oracle = comparison.results["adaptive"], comparison.results["oracle"]
    assert adaptive.saturation_fraction == 0.0
    assert np.all(adaptive.rms_error_over(0.5)[:6] < 2.0 * oracle.rms_error_over(0.5)[:6] + 1e-5)


def test_tables_render(short):
    table = comparison_table(short)
    assert "| nominal RMS, last period [rad] |" in table and table.count("\n") == 6
    rows = baselines_table({"ideal": short}).splitlines()
    assert len(rows) == 2 + 5 and rows[2].startswith("| ideal | nominal |")
    assert rows[0].count("|") == 9  # 8 columns; no learned run here, so no "beats learned" entries
    assert all("| – | " in row for row in rows[2:])
    assert "| nominal | – | – | – | – | – |" in payload_table(short)


def test_baseline_labels_and_configs():
    base = IiwaTrackingConfig()
    measured = baseline_config(base, "learned_measured")
    assert measured.controller == "learned" and measured.learning.acceleration_input == "measured"
    assert baseline_config(base, "drake_idc").controller == "drake_idc"
    assert BASELINES[0] == "pd" and BASELINES[-1] == "oracle"
    with pytest.raises(ValueError, match="baseline_config.label"):
        baseline_config(base, "mpc")
    with pytest.raises(ValueError, match="run_iiwa_baselines.scenarios"):
        run_iiwa_baselines(base, scenarios=("lunar",))


@pytest.mark.slow
def test_the_payload_scenario_attaches_half_way():
    scenarios = run_iiwa_baselines(IiwaTrackingConfig(duration_s=1.0), scenarios=("payload",),
                                   labels=("nominal", "oracle"))
    result = scenarios["payload"].results["oracle"]
    assert result.config.payload == Payload(attach_at_s=0.5)


def test_robustness_grid_configs_are_picklable_and_cover_every_condition():
    points = iiwa_robustness_points(quick=True)
    assert [p.condition for p in points] == [c for c in CONDITIONS for _ in range(3)]
    configs = iiwa_robustness_configs(points)
    assert len(configs) == 3 * len(points) and pickle.loads(pickle.dumps(configs)) == configs
    by_condition = {(p.condition, p.value): p.configs["learned"] for p in points}
    assert by_condition[("encoder_bits", 24.0)].sensing.encoder_bits == 24
    assert by_condition[("delay_ms", 5.0)].disturbances.delay_s == pytest.approx(5e-3)
    assert by_condition[("torque_noise", 3.0)].disturbances.torque_noise_std == 3.0
    scaled = by_condition[("friction_scale", 3.0)].friction
    assert scaled.viscous[0] == pytest.approx(3 * 0.24150)
    assert by_condition[("friction_scale", 0.0)].friction is False
    heavy = by_condition[("payload_kg", 4.0)].payload
    assert heavy.mass_kg == 4.0 and heavy.attach_at_s == 4.0  # picked up at half the 8-s run
    assert by_condition[("payload_kg", 0.0)].payload is None
    assert all(c.duration_s == 8.0 for c in configs)


@dataclass
class _Error:
    type: str
    message: str


@dataclass
class _Record:
    result: object
    error: object = None


def test_robustness_summary_from_records():
    points = iiwa_robustness_points(quick=True, conditions=("mismatch",))
    records = []
    for point in points:
        for controller in point.configs:
            scale = {"nominal": 10.0, "learned": 1.0, "oracle": 0.5}[controller]
            records.append(_Record({"final_period_rms_error": list(scale * np.arange(1.0, 8.0)),
                                    "real_time_factor": 4.0}))
    records[4] = _Record(None, _Error("ValueError", "boom"))  # the learned run of the second point
    rows = summarize_iiwa_robustness(records, points)
    assert rows[0]["nominal_over_learned"] == (10.0, 10.0, 10.0) and rows[0]["learned_over_oracle"] == (2.0,) * 3
    assert rows[1]["nominal_over_learned"] is None and rows[1]["errors"] == ["learned: ValueError: boom"]
    json.dumps(rows)
    assert "| mismatch | 0.3 | – | – | – | learned: ValueError: boom |" in robustness_table(rows)
    with pytest.raises(ValueError, match="summarize_iiwa_robustness.records"):
        summarize_iiwa_robustness(records[:-1], points)
