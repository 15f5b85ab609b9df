"""``fl-drake reproduce --quick``: the report, the metrics JSON and every figure; its tables come from the JSON."""

from __future__ import annotations

import json

import pytest

from fl_drake.cli import main
from fl_drake.reporting import ReproduceConfig, report_tables


@pytest.mark.slow
def test_reproduce_quick_writes_report_json_and_figures(tmp_path, capsys):
    out = tmp_path / "repro"
    assert main(["reproduce", "--quick", "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    for heading in ("## iiwa 7, 20 % mismatch, ideal encoder", "## Pendubot (default robot), 30 % mismatch, seed 0"):
        assert heading in report
    for row in ("| nominal RMS, last period [rad] |", "| learned RMS, last period [rad] |",
                "| learned, paper's GP input (q, q̇, q̈) RMS, last period [rad] |", "| oracle RMS, last period [rad] |",
                "| nominal / learned |", "| learned / oracle |"):
        assert row in report
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["quick"] is True and set(metrics["iiwa"]) == {"ideal", "paper_input"}
    ideal = metrics["iiwa"]["ideal"]
    assert len(ideal["nominal_over_learned"]) == 7
    # Even the 4 s quick run learns: the learned loop beats nominal on every moving joint by far.
    assert min(ideal["nominal_over_learned"][:6]) > 5
    run = metrics["pendubot"]["default"]
    assert run["iterations"], "the Pendubot loop ran no iteration"
    # A successful trial's record covers the benchmark's 10-s window (a diverging trial stops early).
    assert all(it["record_duration_s"] >= 10.0 - 1e-9 for it in run["iterations"] if it["success"])
    assert any(it["success"] for it in run["iterations"])
    for name in ("fig2_iiwa.png", "rms_bars_iiwa.png", "fig4_pendubot_default.png", "fig5_pendubot.png"):
        assert (out / name).stat().st_size > 10_000
        assert f"]({name})" in report
    # Every table of the report is the rendering of metrics.json.
    for table in report_tables(metrics).values():
        assert table in report
    assert "report.md" in capsys.readouterr().out


def test_reproduce_config_rejects_bad_values():
    with pytest.raises(ValueError, match="ReproduceConfig.out_dir: expected a non-empty path"):
        ReproduceConfig(out_dir="")
    with pytest.raises(ValueError, match="ReproduceConfig.quick: expected a bool, received 'yes'"):
        ReproduceConfig(out_dir="x", quick="yes")
    with pytest.raises(ValueError, match="ReproduceConfig.iiwa: expected a IiwaTrackingConfig or None"):
        ReproduceConfig(out_dir="x", iiwa={"mismatch": 0.2})
