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
