"""The fully actuated experiment for any robot: TrackingConfig, your own nominal model, model-file errors that
name the fix.

The robot is the damped two-link arm of ``_helpers`` (links base, l1, l2; joints j1, j2), written to a file.
"""

from __future__ import annotations

import warnings
from dataclasses import fields, replace

import numpy as np
import pytest
from _helpers import damped_two_link_urdf, two_link_urdf

import fl_drake
from fl_drake.config.disturbances import Disturbances
from fl_drake.controller import build_iiwa_controller, build_tracking_controller
from fl_drake.diagrams import build_tracking_diagram
from fl_drake.experiments import IiwaTrackingConfig, TrackingConfig, run_iiwa_tracking, run_tracking
from fl_drake.models import IIWA7_URDF
from fl_drake.world import FrictionParameters


@pytest.fixture
def arm(tmp_path):
    path = tmp_path / "two_link.urdf"
    path.write_text(damped_two_link_urdf())
    return path


def _write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return path


def _heavier_l1(tmp_path):
    text = damped_two_link_urdf().replace('<mass value="1.3"/>', '<mass value="1.5"/>')
    return _write(tmp_path, "heavier.urdf", text)


def test_names_for_any_robot_and_the_iiwa_preset():
    assert fl_drake.TrackingConfig is TrackingConfig and fl_drake.run_tracking is run_tracking
    assert fl_drake.build_tracking_controller is build_tracking_controller
    assert issubclass(IiwaTrackingConfig, TrackingConfig)
    assert [f.name for f in fields(IiwaTrackingConfig)] == [f.name for f in fields(TrackingConfig)]
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the preset is no deprecated alias
        preset = IiwaTrackingConfig()
        controller = build_iiwa_controller(IiwaTrackingConfig(controller="nominal"))
    assert preset.is_default_model and preset.trajectory.num_joints == 7
    assert controller.num_positions == 7
    assert callable(run_iiwa_tracking)
    with pytest.raises(ValueError, match=r"TrackingConfig\.model_path: expected a model file .* IiwaTrackingConfig"):
        TrackingConfig()


def test_a_model_file_gets_a_default_motion_inside_its_limits_and_runs(arm):
    config = TrackingConfig(model_path=arm, weld_frame="base", controller="nominal", duration_s=0.3)
    assert config.trajectory.center == (0.0, 0.0) and config.trajectory.amplitude == (0.4, 0.4)
    assert replace(config, seed=1).trajectory == config.trajectory
    result = run_tracking(config)
    assert result.q.shape[1] == 2 and np.all(np.isfinite(result.q))
    assert result.perturbation.relative_error == pytest.approx(0.2)


def test_your_nominal_model_replaces_the_perturbation_and_reports_the_real_difference(arm, tmp_path):
    config = TrackingConfig(model_path=arm, weld_frame="base", nominal_model_path=_heavier_l1(tmp_path),
                            controller="nominal", mismatch=0.3, seed=4)
    controller = build_tracking_controller(config)
    l1 = controller.nominal_plant.GetBodyByName("l1")
    assert l1.get_mass(controller.nominal_context) == pytest.approx(1.5)
    rows = {row["body"]: row for row in controller.perturbation.as_rows()}
    assert rows["l1"]["true_mass"] == pytest.approx(1.3) and rows["l1"]["nominal_mass"] == pytest.approx(1.5)
    assert rows["l2"]["true_mass"] == rows["l2"]["nominal_mass"] == pytest.approx(0.7)
    np.testing.assert_allclose(rows["l2"]["true_com"], rows["l2"]["nominal_com"])
    assert controller.perturbation.relative_error == pytest.approx(0.2 / 1.3)
    tracking = build_tracking_diagram(config)  # the true plant stays model_path
    assert tracking.plant.GetBodyByName("l1").default_mass() == pytest.approx(1.3)
    oracle = build_tracking_controller(replace(config, controller="oracle"))
    assert oracle.perturbation is None
    assert oracle.nominal_plant.GetBodyByName("l1").get_mass(oracle.nominal_context) == pytest.approx(1.3)


def test_the_true_file_as_nominal_model_tracks_like_the_oracle(arm):
    base = TrackingConfig(model_path=arm, weld_frame="base", duration_s=0.3)
    own = run_tracking(replace(base, controller="nominal", nominal_model_path=arm))
    oracle = run_tracking(replace(base, controller="oracle"))
    assert own.perturbation.relative_error == 0.0
    np.testing.assert_allclose(own.tau, oracle.tau, rtol=1e-9, atol=1e-9)


def test_the_iiwa_preset_takes_your_nominal_model(tmp_path):
    text = IIWA7_URDF.read_text()
    assert text.count('<mass value="2.7258"/>') == 1
    path = _write(tmp_path, "my_iiwa.urdf", text.replace('<mass value="2.7258"/>', '<mass value="3.0"/>'))
    controller = build_iiwa_controller(IiwaTrackingConfig(nominal_model_path=path, controller="nominal"))
    changed = [row for row in controller.perturbation.as_rows() if row["true_mass"] != row["nominal_mass"]]
    assert len(changed) == 1 and changed[0]["nominal_mass"] == pytest.approx(3.0)
    assert controller.perturbation.relative_error == pytest.approx(3.0 / 2.7258 - 1.0)


@pytest.mark.parametrize("joints, match", [
    (("k1", "k2"), r"nominal_model_path: expected a model of the robot's 2 joints \(j1, j2\), received .* 2 joints "
                   r"\(k1, k2\)"),
    (("j1",), r"nominal_model_path: expected a model of the robot's 2 joints \(j1, j2\), received .* 1 joints \(j1\)"),
])
def test_a_nominal_model_of_other_joints_is_refused_naming_both(arm, tmp_path, joints, match):
    text = damped_two_link_urdf()
    if joints == ("k1", "k2"):
        text = text.replace('"j1"', '"k1"').replace('"j2"', '"k2"')
    else:  # the second joint welded: one joint left
        text = text.replace('<joint name="j2" type="revolute">', '<joint name="j2" type="fixed">')
        text = two_link_urdf(text[text.index("  <link name=\"l1\">"):text.index("  <transmission")], (1,))
    other = _write(tmp_path, "other.urdf", text)
    config = TrackingConfig(model_path=arm, weld_frame="base", nominal_model_path=other, controller="nominal")
    with pytest.raises(ValueError, match=match):
        build_tracking_controller(config)


def test_model_file_errors_name_the_fix(arm, tmp_path):
    bare = _write(tmp_path, "bare.urdf", damped_two_link_urdf(actuator_order=()))
    with pytest.raises(ValueError, match="the model has no actuators: URDF needs transmissions"):
        TrackingConfig(model_path=bare, weld_frame="base")
    with pytest.raises(ValueError, match=r"TrackingConfig\.weld_frame: .*floating base \(body base\); set `weld_frame` "
                                         r"\(one of base, l1, l2\)"):
        TrackingConfig(model_path=arm)
    with pytest.raises(ValueError, match=r"TrackingConfig\.weld_frame: expected a frame of the model in model_path "
                                         r"\(one of base, l1, l2\), received 'world_base'"):
        TrackingConfig(model_path=arm, weld_frame="world_base")
    trajectory = IiwaTrackingConfig().trajectory
    with pytest.raises(ValueError, match=r"weld_frame: .*received 'world_base'"):  # also with a stated trajectory
        build_tracking_diagram(IiwaTrackingConfig(model_path=arm, weld_frame="world_base", trajectory=trajectory))
    with pytest.raises(ValueError, match="`True` is the iiwa preset; pass `FrictionParameters` for n joints"):
        TrackingConfig(model_path=arm, weld_frame="base", friction=True)
    friction = FrictionParameters(viscous=(0.1, 0.1), coulomb=(0.0, 0.0))
    assert TrackingConfig(model_path=arm, weld_frame="base", friction=friction).friction_parameters() == friction
    seven = TrackingConfig(model_path=arm, weld_frame="base", friction=FrictionParameters.iiwa_default())
    with pytest.raises(ValueError, match=r"TrackingConfig\.friction: expected FrictionParameters for the model's 2 "
                                         r"joints, received '7 joints'"):
        build_tracking_controller(seven)
    unknown_body = Disturbances(plant_scaling={"l9.mass": 1.5})
    scaled = TrackingConfig(model_path=arm, weld_frame="base", disturbances=unknown_body)
    with pytest.raises(ValueError, match=r"TrackingConfig\.disturbances\.plant_scaling: expected keys .*\(one of base, "
                                         r"l1, l2\), received 'l9\.mass'"):
        build_tracking_controller(scaled)  # at build time, not when the run sets the initial state
    missing = tmp_path / "missing_gp.npz"
    config = TrackingConfig(model_path=arm, weld_frame="base", initial_gp=missing)
    with pytest.raises(ValueError, match=r"TrackingConfig\.initial_gp: expected an existing GP file, received "
                                         r".*missing_gp\.npz"):
        build_tracking_controller(config)


def test_a_weld_frame_without_a_model_file_is_refused():
    from fl_drake.experiments import IiwaTrackingConfig

    with pytest.raises(ValueError, match=r"IiwaTrackingConfig.weld_frame: expected None unless a model file is given"):
        IiwaTrackingConfig(weld_frame="iiwa_link_0")
