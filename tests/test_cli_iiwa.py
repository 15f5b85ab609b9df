"""``fl-drake iiwa``: the table, figures and metrics; GP save / load; refused inputs exit with code 2."""

from __future__ import annotations

import argparse
import json

import pytest

from fl_drake.cli import iiwa, main


def _parser():
    parser = argparse.ArgumentParser()
    iiwa.add_parser(parser.add_subparsers(dest="command"))
    return parser


def test_cli_writes_table_figures_metrics_and_the_gp(tmp_path, capsys):
    gp = tmp_path / "gp.npz"
    args = _parser().parse_args(["iiwa", "--duration", "0.3", "--encoder-bits", "20", "--out", str(tmp_path),
                                 "--save-gp", str(gp)])
    assert args.func(args) == 0
    out = capsys.readouterr().out
    assert "| nominal / learned |" in out and "| learned / oracle |" in out
    metrics = json.loads((tmp_path / "iiwa_metrics.json").read_text())
    assert metrics["config"]["sensing"]["encoder_bits"] == 20
    assert metrics["config"]["estimator"]["smoothing_window"] is not None  # the sensor-aware rule
    assert len(metrics["learned"]["final_period_rms_error"]) == 7
    assert (tmp_path / "fig2_iiwa.png").is_file() and (tmp_path / "rms_bars_iiwa.png").is_file() and gp.is_file()
    # The saved GP starts another run; one of the paper's input layout is refused before anything runs.
    assert main(["iiwa", "--duration", "0.2", "--out", str(tmp_path / "warm"), "--load-gp", str(gp)]) == 0
    assert main(["iiwa", "--duration", "0.2", "--out", str(tmp_path / "x"), "--load-gp", str(gp),
                 "--gp-input", "measured"]) == 2
    assert "inputs" in capsys.readouterr().err


def test_cli_gp_input_and_disturbance_flags(tmp_path, capsys):
    parser = _parser()
    assert parser.parse_args(["iiwa"]).gp_input == "commanded"
    args = parser.parse_args(["iiwa", "--duration", "0.2", "--gp-input", "measured", "--torque-noise", "0.1",
                              "--out", str(tmp_path)])
    assert args.func(args) == 0
    config = json.loads((tmp_path / "iiwa_metrics.json").read_text())["config"]
    assert config["learning"]["acceleration_input"] == "measured"
    assert config["disturbances"]["torque_noise_std"] == 0.1
    with pytest.raises(SystemExit):
        parser.parse_args(["iiwa", "--gp-input", "q_ddot"])


def test_cli_payload_needs_a_period_before_and_after(tmp_path, capsys):
    assert main(["iiwa", "--duration", "1", "--payload-kg", "2", "--out", str(tmp_path)]) == 2
    assert "run_iiwa_payload.payload" in capsys.readouterr().err
    args = _parser().parse_args(["iiwa", "--compare", "--payload-kg", "2", "--payload-at", "10"])
    assert args.compare and args.payload_kg == 2.0 and args.payload_at == 10.0
