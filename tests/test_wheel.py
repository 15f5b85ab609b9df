"""The model files ship inside the built wheel: a non-editable install loads both robots from anywhere."""

from __future__ import annotations

import os
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]

_CHECK = """
import fl_drake, fl_drake.models as m
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.parsing import Parser
assert m.MODELS_DIR.is_relative_to(__import__('pathlib').Path(fl_drake.__file__).parent), m.MODELS_DIR
for add, dofs in ((m.add_iiwa7, 7), (m.add_pendubot, 2)):
    plant = MultibodyPlant(0.0); add(plant); plant.Finalize(); assert plant.num_positions() == dofs
plant = MultibodyPlant(0.0); parser = Parser(plant); m.register_model_package(parser)
parser.AddModelsFromUrl("package://fl_drake_models/pendubot/pendubot.urdf")
print(fl_drake.__file__)
"""


@pytest.mark.slow
def test_wheel_ships_models_and_loads_them_outside_the_repository(tmp_path):
    wheel_dir = tmp_path / "wheels"
    subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(wheel_dir),
         str(REPO)],
        check=True, capture_output=True, text=True,
    )
    (wheel,) = wheel_dir.glob("fl_drake-*.whl")
    names = zipfile.ZipFile(wheel).namelist()
    for expected in ("fl_drake/_model_files/package.xml", "fl_drake/_model_files/iiwa7/iiwa7.urdf",
                     "fl_drake/_model_files/pendubot/pendubot.urdf"):
        assert expected in names
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "-q", "--target", str(target), str(wheel)],
        check=True, capture_output=True, text=True,
    )
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    env = {**os.environ, "PYTHONPATH": str(target), "OPENBLAS_NUM_THREADS": "1"}
    result = subprocess.run([sys.executable, "-c", _CHECK], cwd=elsewhere, env=env, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert Path(result.stdout.strip()).is_relative_to(target)
