"""``fl-drake track --model FILE --weld-frame NAME``: the tracking experiment on a robot of your own."""

from __future__ import annotations

import json

from _helpers import damped_two_link_urdf

from fl_drake.cli import main


def _arm(tmp_path):
    path = tmp_path / "two_link.urdf"
    path.write_text(damped_two_link_urdf())
    return path


def test_track_runs_the_chosen_controllers_and_writes_the_metrics(tmp_path, capsys):
    out = tmp_path / "out"
    code = main(["track", "--model", str(_arm(tmp_path)), "--weld-frame", "base", "--duration", "0.3",
                 "--controller", "nominal", "oracle", "--out", str(out)])
    assert code == 0
    text = capsys.readouterr().out
    assert "| quantity | j1 | j2 | real-time factor |" in text
    assert "nominal RMS, last period [rad]" in text and "oracle RMS, last period [rad]" in text
    metrics = json.loads((out / "track_metrics.json").read_text())
    assert set(metrics) >= {"nominal", "oracle"} and len(metrics["nominal"]["rms_error"]) == 2


def test_track_takes_your_nominal_model(tmp_path, capsys):
    arm = _arm(tmp_path)
    code = main(["track", "--model", str(arm), "--weld-frame", "base", "--nominal-model", str(arm), "--duration",
                 "0.2", "--controller", "nominal"])
    assert code == 0 and "nominal RMS" in capsys.readouterr().out


def test_track_refuses_bad_inputs_before_the_run_naming_them(tmp_path, capsys):
    arm = _arm(tmp_path)
    blocker = tmp_path / "a_file"
    blocker.write_text("")
    cases = [
        (["--model", str(tmp_path / "missing.urdf"), "--weld-frame", "base"], "--model: expected an existing"),
        (["--model", str(arm), "--weld-frame", "nope"], "weld_frame: expected a frame of the model in model_path "
                                                        "(one of base, l1, l2), received 'nope'"),
        (["--model", str(arm)], "set `weld_frame`"),
        (["--model", str(arm), "--weld-frame", "base", "--out", str(blocker / "sub")],
         "track.--out: expected a writable directory"),
    ]
    for args, message in cases:
        assert main(["track", *args, "--duration", "0.2", "--controller", "nominal"]) == 2
        captured = capsys.readouterr()
        assert message in captured.err, captured.err
        assert "RMS" not in captured.out  # nothing ran
