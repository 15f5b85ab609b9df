"""The any-start policy: a library planned from a grid of rest states, saved with the policy, swinging up after a
reset of the global protocol.

The policy is the committed DFKI C.0 robustness policy (learned in two trials); its library is planned here from
the 2 × 2 grid (three starts: the fourth is the goal) with the loop's own planner settings.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fl_drake.analysis.uptime import GlobalResets
from fl_drake.controller import build_pendubot_controller, wrap_angle
from fl_drake.experiments import SwingUpPolicy, build_swingup_library, simulate_global_protocol
from fl_drake.experiments.pendubot_robustness import dfki_learning_config
from fl_drake.interfaces import DfkiPendubotController
from fl_drake.planning import SwingUpLibraryConfig
from fl_drake.planning.residual_dynamics import PendubotDynamics

POLICY = Path(__file__).resolve().parent / "data" / "pendubot_policy_v1"  # DFKI C.0's robustness policy, v1


@pytest.fixture(scope="module")
def policy() -> SwingUpPolicy:
    base = SwingUpPolicy.load(POLICY)
    library = build_swingup_library(base, dfki_learning_config(0), SwingUpLibraryConfig(starts_per_joint=2))
    return replace(base, library=library)


def test_the_library_plans_every_grid_start_to_a_goal_copy(policy):
    library = policy.library
    assert library.size == 4 and not library.failures              # the policy's own plan + three grid starts
    assert library.schedules[0] is policy.schedule
    np.testing.assert_allclose(library.starts[1:, :2], [[-np.pi, -np.pi], [0.0, 0.0], [0.0, -np.pi]])  # snake
    for start, schedule in zip(library.starts, library.schedules, strict=True):
        np.testing.assert_allclose(schedule.states[0], start, atol=1e-6)
        end = schedule.states[-1]
        np.testing.assert_allclose(wrap_angle(end[:2] - np.array([np.pi, 0.0])), 0.0, atol=1e-6)
        np.testing.assert_allclose(end[2:], 0.0, atol=1e-6)
        assert np.abs(schedule.torques).max() <= policy.nominal_parameters.torque_limit * (1 + 1e-6)
    assert (library.planner_times_s[1:] > 0.0).all()


def test_the_home_regulator_stabilises_hanging_on_the_learned_model(policy):
    dynamics = PendubotDynamics(policy.nominal_parameters, policy.passive_gp, policy.actuated_gp)
    A, B = dynamics.pfl_linearization(np.zeros(4), 0.0)
    closed = A - B @ policy.library.home_gain
    assert np.linalg.eigvals(closed).real.max() < -0.1


def test_the_library_is_saved_and_loaded_with_the_policy(policy, tmp_path):
    back = SwingUpPolicy.load(policy.save(tmp_path / "policy"))
    assert back.library is not None and back.library.size == policy.library.size
    for a, b in zip(policy.library.schedules, back.library.schedules, strict=True):
        np.testing.assert_array_equal(a.gains, b.gains)
    np.testing.assert_array_equal(back.library.home_gain, policy.library.home_gain)
    plain = SwingUpPolicy.load(replace(policy, library=None).save(tmp_path / "policy"))  # the file is removed
    assert plain.library is None


def test_the_controller_uses_the_library_and_exports_the_active_plan(policy):
    controller = build_pendubot_controller(policy)
    assert type(controller.systems["stabilizer"]).__name__ == "LibraryStabilizer"
    assert controller.diagram.HasOutputPort("active_plan")
    plain = build_pendubot_controller(replace(policy, library=None))
    assert type(plain.systems["stabilizer"]).__name__ == "TrajectoryStabilizer"


def test_after_a_reset_it_swings_up_again(policy):
    # the reset sends the robot toward (1.5, −2.0) (shoulder out, elbow folded back) at 3 s; it is handed back
    # moving, 0.2 s later, and must be up again by the end of the run
    true = policy.learned_on
    resets = GlobalResets(times=np.array([3.0]), states=np.array([[1.5, -2.0, 0.0, 0.0]]), duration_s=9.0)
    controller = DfkiPendubotController(policy, policy.settings.period_s)
    result = simulate_global_protocol(controller, true, resets, dt=policy.settings.period_s)
    assert result.swingups == 2, result.summary()
    assert np.isfinite(result.time_to_up_s).all() and result.time_to_up_s[1] < 4.0
