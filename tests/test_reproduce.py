"""``fl-drake reproduce --quick`` writes the report, the metrics JSON and every figure."""

from __future__ import annotations

import json

import pytest

from fl_drake.cli import main
from fl_drake.experiments import ReproduceConfig


@pytest.mark.slow
def test_reproduce_quick_writes_report_json_and_figures(tmp_path, capsys):
    out = tmp_path / "repro"
    assert main(["reproduce", "--quick", "--out", str(out)]) == 0
    report = (out / "report.md").read_text()
    for heading in ("### iiwa 7, 20 % mismatch, ideal encoder", "### Pendubot swing-up, 30 % mismatch, seed 0"):
        assert heading in report
    for row in ("| nominal FL |", "| learned FL, GP input (q, q̇, u) |", "| learned FL, paper's GP input (q, q̇, q̈) |",
                "| oracle FL (true model) |", "| nominal / learned |", "| 1 |"):
        assert row in report
    metrics = json.loads((out / "metrics.json").read_text())
    assert metrics["quick"] is True
    assert set(metrics["iiwa"]) == {"ideal", "paper_input"}
    ideal = metrics["iiwa"]["ideal"]
    assert len(ideal["nominal_over_learned"]) == 7
    # Even the 4 s quick run learns: the learned loop beats nominal on every moving joint.
    assert min(ideal["nominal_over_learned"][:6]) > 5
    assert metrics["pendubot"]["iterations"], "the Pendubot loop ran no iteration"
    for name in ("fig2_iiwa.png", "rms_bars_iiwa.png", "fig4_pendubot.png", "fig5_pendubot.png"):
        assert (out / name).stat().st_size > 10_000
        assert f"]({name})" in report
    assert "report.md" in capsys.readouterr().out


def test_reproduce_config_rejects_bad_values():
    with pytest.raises(ValueError, match="ReproduceConfig.out_dir: expected a non-empty path"):
        ReproduceConfig(out_dir="")
    with pytest.raises(ValueError, match="ReproduceConfig.quick: expected a bool, received 'yes'"):
        ReproduceConfig(out_dir="x", quick="yes")
    with pytest.raises(ValueError, match="ReproduceConfig.iiwa: expected an IiwaTrackingConfig"):
        ReproduceConfig(out_dir="x", iiwa={"mismatch": 0.2})
