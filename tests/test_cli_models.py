"""``fl-drake models`` prints both robots' summaries."""

from __future__ import annotations

import shutil
import subprocess

import pytest

from fl_drake.cli import main


def test_models_command_prints_both_tables(capsys):
    assert main(["models"]) == 0
    out = capsys.readouterr().out
    assert "## iiwa7: 7 dofs, actuated 7" in out
    assert "moving bodies 15.2233 kg" in out
    assert "| iiwa_joint_1 | yes | -2.967 | 2.967 | 1.71 | 176 |" in out
    assert "## pendubot: 2 dofs, actuated 1 (shoulder), passive 1 (elbow)" in out
    assert "| elbow | no | -inf | inf | inf | passive |" in out


def test_console_script_is_installed():
    executable = shutil.which("fl-drake")
    if executable is None:
        pytest.fail("the console script fl-drake is not on PATH: install the package with the README's command")
    result = subprocess.run([executable, "models"], capture_output=True, text=True, check=True)
    assert "pendubot" in result.stdout


def test_unknown_command_exits_with_usage_error(capsys):
    with pytest.raises(SystemExit) as info:
        main(["fly"])
    assert info.value.code == 2
    assert "invalid choice: 'fly'" in capsys.readouterr().err


def test_models_file_is_a_preflight_check_of_your_robot(tmp_path, capsys):
    from _helpers import damped_two_link_urdf

    path = tmp_path / "two_link.urdf"
    path.write_text(damped_two_link_urdf())
    assert main(["models", str(path), "--weld-frame", "base"]) == 0
    out = capsys.readouterr().out
    assert "## two_link: 2 dofs, actuated 2 (j1, j2), passive 0" in out
    assert "| j1 | yes | -3 | 3 | 10 | 30 |" in out and "| j2 | yes | -3 | 3 | 10 | 12 |" in out
    assert "weld: base welded to the world" in out
    assert f"fl-drake track: ready (--model {path} --weld-frame base)" in out


def test_models_file_names_the_fix_of_a_model_file_error(tmp_path, capsys):
    from _helpers import damped_two_link_urdf

    from fl_drake.models import PENDUBOT_URDF

    arm, bare = tmp_path / "two_link.urdf", tmp_path / "bare.urdf"
    arm.write_text(damped_two_link_urdf())
    bare.write_text(damped_two_link_urdf(actuator_order=()))
    for args, message in [([str(arm)], "floating base (body base); set `weld_frame` (one of base, l1, l2)"),
                          ([str(arm), "--weld-frame", "l9"], "weld_frame: expected a frame of the model"),
                          ([str(bare), "--weld-frame", "base"], "the model has no actuators: URDF needs transmissions"),
                          (["--weld-frame", "base"], "--weld-frame: expected a model FILE")]:
        assert main(["models", *args]) == 2
        assert message in capsys.readouterr().err
    assert main(["models", str(PENDUBOT_URDF), "--weld-frame", "base"]) == 1  # under-actuated: summary, not served
    out = capsys.readouterr().out
    assert "fl-drake track: not served: a fully actuated model is needed (passive joints: elbow" in out
