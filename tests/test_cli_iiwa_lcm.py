"""``fl-drake iiwa-lcm``: both sides on memq:// with --simulated-robot; refusals exit with code 2 before any run."""

from __future__ import annotations

import json

from fl_drake.cli import main


def test_simulated_robot_compare_prints_ratios_and_writes_json(tmp_path, capsys):
    assert main(["iiwa-lcm", "--simulated-robot", "--compare", "--duration", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "nominal/learned (joints 1-6)" in out and "learned/oracle (joints 1-6)" in out
    assert "bus delay: measurement 0 period(s), actuation 1 period(s) of 5 ms; stated 1" in out
    report = json.loads((tmp_path / "iiwa_lcm.json").read_text())
    assert set(report["controllers"]) == {"nominal", "learned", "oracle"}
    assert report["status_period_s"] == 0.005 and report["bus_delay"]["actuation_periods"] == 1
    assert report["controllers"]["learned"]["gp_points"] > 0
    assert all(len(c["rms_error_rad"]) == 7 for c in report["controllers"].values())


def test_one_simulated_controller(capsys):
    assert main(["iiwa-lcm", "--simulated-robot", "--controller", "nominal", "--duration", "0.2"]) == 0
    assert "nominal: RMS error per joint [mrad]" in capsys.readouterr().out


def test_a_driver_that_never_speaks_is_a_named_error(capsys):
    assert main(["iiwa-lcm", "--lcm-url", "memq://", "--duration", "1", "--wait", "0.2"]) == 2
    assert "iiwa-lcm.--lcm-url: expected an IIWA_STATUS status within 0.2 s on 'memq://', received none" in \
        capsys.readouterr().err


def test_refusals_come_before_the_run(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["iiwa-lcm", "--simulated-robot", "--out", str(blocker / "sub")]) == 2
    assert "iiwa-lcm.--out: expected a writable directory" in capsys.readouterr().err
    assert main(["iiwa-lcm", "--simulated-robot", "--lcm-url", "udpm://239.255.76.67:7667"]) == 2
    assert "iiwa-lcm.--lcm-url: expected memq:// with --simulated-robot" in capsys.readouterr().err
    assert main(["iiwa-lcm", "--simulated-robot", "--status-period", "0.001"]) == 2
    assert "iiwa-lcm.--status-period: expected the simulated driver's 0.005 s" in capsys.readouterr().err
    assert main(["iiwa-lcm", "--compare", "--lcm-url", "memq://"]) == 2
    assert "iiwa-lcm.--compare: expected --simulated-robot" in capsys.readouterr().err
    assert main(["iiwa-lcm", "--simulated-robot", "--duration", "0"]) == 2
    assert "iiwa-lcm.--duration: expected a number > 0" in capsys.readouterr().err


def _driver_config():
    from fl_drake.experiments import IiwaTrackingConfig
    from fl_drake.interfaces import IiwaLcmConfig

    return IiwaLcmConfig(IiwaTrackingConfig(controller="nominal", period_s=0.005), status_period_s=0.005)


def _one_status(lcm, q, utime=1_000_000):
    from fl_drake.interfaces import nan_status

    lcm.Publish("IIWA_STATUS", nan_status(utime, q).encode())  # finite q: a plain status


def test_the_driver_path_starts_from_the_first_status_and_stops_on_a_stale_one(capsys):
    import pytest
    from pydrake.lcm import DrakeLcm

    from fl_drake.cli.iiwa_lcm import run_with_driver
    from fl_drake.interfaces import StatusError

    config = _driver_config()
    q0 = config.tracking.trajectory.evaluate(0.0)[0]
    lcm = DrakeLcm("memq://")  # the robot's clock is at 1 s: the controller's origin
    report = run_with_driver(config, lcm, 0.03, wait_s=0.5,  # 30 ms: the one status is still young enough
                             on_listening=lambda: _one_status(lcm, q0))
    assert report["mode"] == "driver" and len(report["controllers"]["nominal"]["rms_error_rad"]) == 7
    lcm = DrakeLcm("memq://")
    with pytest.raises(StatusError, match=r"expected a status at most 0\.05 s old"):
        run_with_driver(config, lcm, 0.2, wait_s=0.5, on_listening=lambda: _one_status(lcm, q0))
    lcm = DrakeLcm("memq://")
    with pytest.raises(ValueError, match=r"iiwa-lcm\.--max-start-error: expected the arm within 0\.05 rad"):
        run_with_driver(config, lcm, 0.2, wait_s=0.5, on_listening=lambda: _one_status(lcm, q0 + 0.2))
