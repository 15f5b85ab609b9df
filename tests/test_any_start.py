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
from fl_drake.experiments import (
    AcrobotSwingUpConfig,
    SwingUpPolicy,
    build_swingup_library,
    simulate_global_protocol,
)
from fl_drake.experiments.pendubot_robustness import dfki_learning_config
from fl_drake.interfaces import DfkiPendubotController
from fl_drake.planning import SwingUpLibraryConfig
from fl_drake.planning.residual_dynamics import PendubotDynamics

POLICY = Path(__file__).resolve().parent / "data" / "pendubot_policy_v1"  # DFKI C.0's robustness policy, v1


@pytest.fixture(scope="module")
def policy() -> SwingUpPolicy:
    base = SwingUpPolicy.load(POLICY)
    library = build_swingup_library(base, dfki_learning_config(0),
                                    SwingUpLibraryConfig(starts_per_joint=2, growth_plans=0))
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
    assert controller.systems["stabilizer"].actuated_joint == 0
    acrobot = build_pendubot_controller(replace(policy, actuated_joint=1))    # the elbow's policy: its joint brakes
    assert acrobot.systems["stabilizer"].actuated_joint == 1


def test_after_resets_it_swings_up_again(policy):
    # three resets (3, 8, 13 s) toward rest states off the 2 × 2 grid; each hands the robot back moving, 0.2 s
    # later. With four plans the library is sparse: an entry at the edge of the entry radius can lose the robot
    # (measured: the nearest-sample rule swings up in all four segments, the default least-time-left rule in three:
    # after the reset to (1.5, −2.0) it goes home, enters plan 0 at 0.6 from it, 0.04 s of plan time later than
    # the nearest sample, and strays), so three of the four segments must swing up, each within 4 s of its start
    true = policy.learned_on
    resets = GlobalResets(times=np.array([3.0, 8.0, 13.0]),
                          states=np.array([[1.5, -2.0, 0.0, 0.0], [0.7, 2.5, 0.0, 0.0], [-0.5, -2.5, 0.0, 0.0]]),
                          duration_s=18.0)
    controller = DfkiPendubotController(policy, policy.settings.period_s)
    result = simulate_global_protocol(controller, true, resets, dt=policy.settings.period_s)
    assert result.swingups >= 3, result.summary()
    up = np.isfinite(result.time_to_up_s)
    assert up[0] and up.sum() >= 3 and (result.time_to_up_s[up] < 4.0).all(), result.time_to_up_s


def test_the_library_plans_with_its_own_cost_and_duration_bounds(monkeypatch):
    # the planner the library hands to the loop's planning step, captured there (each start then "fails")
    import fl_drake.experiments.any_start as any_start
    from fl_drake.choices import PlannerCost
    from fl_drake.planning import PlanningError

    seen = []

    def capture(dynamics, planner, warm, horizons, seed_cost):
        seen.append(planner)
        raise PlanningError("captured", "captured", ())

    def planners(policy, config, library):
        seen.clear()
        out = build_swingup_library(policy, config, library)
        assert out.size == 1 and len(out.failures) == 3 and len(seen) == 3
        return seen

    monkeypatch.setattr(any_start, "_plan", capture)
    base = SwingUpPolicy.load(POLICY)
    config = dfki_learning_config(0)
    loop = config.resolved().planning.planner
    # the Pendubot's defaults, then explicit choices
    grid = SwingUpLibraryConfig(starts_per_joint=2, growth_plans=0)
    assert all(p.cost == PlannerCost.MIN_TIME and p.min_duration == 0.7 and p.torque_margin == 0.25
               for p in planners(base, config, grid))
    explicit = SwingUpLibraryConfig(starts_per_joint=2, cost=PlannerCost.EFFORT, min_duration_s=0.8, torque_margin=0.3,
                                    growth_plans=0)
    assert all(p.cost == PlannerCost.EFFORT and p.min_duration == 0.8 and p.torque_margin == 0.3
               for p in planners(base, config, explicit))
    # the acrobot has no library defaults: the loop's own planner settings
    acrobot = replace(base, actuated_joint=1)
    acrobot_config = AcrobotSwingUpConfig(true_parameters=config.true_parameters, mismatch=config.mismatch)
    acrobot_loop = acrobot_config.resolved().planning.planner
    assert all(p.cost == acrobot_loop.cost and p.min_duration == acrobot_loop.min_duration
               and p.torque_margin == acrobot_loop.torque_margin for p in planners(acrobot, acrobot_config, grid))
    assert loop.cost != PlannerCost.MIN_TIME
    # an upper bound is kept as given, and one below the resulting minimum is refused, not raised to it
    assert all(p.max_duration == 1.5 for p in planners(base, config, SwingUpLibraryConfig(starts_per_joint=2,
                                                                                          max_duration_s=1.5,
                                                                                          growth_plans=0)))
    with pytest.raises(ValueError, match=r"library\.max_duration_s.*minimum duration 0\.7"):
        build_swingup_library(base, config, SwingUpLibraryConfig(starts_per_joint=2, max_duration_s=0.5))


def test_the_library_grows_where_simulated_resets_leave_it_uncovered(monkeypatch):
    # every plan "fails" (captured), so the grid's library is the policy's own plan; the simulated runs (faked
    # here) visit two clusters far from it, one given with turned-over positions, and states on the plan
    import fl_drake.experiments.any_start as any_start
    import fl_drake.experiments.global_swingup as global_swingup
    from fl_drake.planning import GROWTH_SEED, PlanningError

    base = SwingUpPolicy.load(POLICY)
    on_plan = base.schedule.states[::40][:5]
    a, b = np.array([0.5 + 2 * np.pi, 1.0, 9.0, -12.0]), np.array([-2.0, 2.5, -6.0, 15.0])
    visited = np.concatenate([on_plan, np.tile(a, (10, 1)), np.tile(b, (5, 1))])
    runs, starts = [], []

    class _Record:
        states, controlled = visited, np.ones(len(visited), bool)

    def protocol(policy, *, true_parameters, seed, resets, duration_s):
        runs.append((policy.library.size, true_parameters, seed, resets, duration_s))
        return _Record()

    def capture(dynamics, planner, warm, horizons, seed_cost):
        starts.append((np.array(planner.x_start), warm))
        raise PlanningError("captured", "captured", ())

    monkeypatch.setattr(global_swingup, "run_global_swingup", protocol)
    monkeypatch.setattr(any_start, "_plan", capture)
    progress = []
    library = build_swingup_library(
        base, dfki_learning_config(0),
        SwingUpLibraryConfig(starts_per_joint=2, growth_plans=3, growth_runs=2, growth_resets=4, growth_duration_s=8.0),
        progress=lambda done, total, seconds, feasible: progress.append((done, total)))
    assert runs == [(1, base.nominal_parameters, GROWTH_SEED, 4, 8.0), (1, base.nominal_parameters, GROWTH_SEED + 1,
                                                                         4, 8.0)]
    grown = starts[3:]                        # after the three grid starts: the two clusters, most visited first
    assert len(grown) == 2 and all(warm is None for _, warm in grown)
    np.testing.assert_allclose(grown[0][0], a - np.array([2 * np.pi, 0, 0, 0]), atol=1e-12)
    np.testing.assert_allclose(grown[1][0], b, atol=1e-12)
    assert library.size == 1 and len(library.failures) == 5
    assert progress[-1] == (5, 6)             # 3 grid + 3 growth announced, 2 grown: the cover ran out


def test_cover_states_picks_the_densest_first_and_wraps_positions():
    from fl_drake.planning import cover_states

    a, b = np.array([3.0, 0.0, 0.0, 0.0]), np.array([0.0, 0.0, 20.0, 0.0])
    near_a = a + np.array([0.2, 0.0, 1.0, 0.0])                          # d = sqrt(0.04 + 0.01) < 0.3
    states = np.array([b, a, near_a, a - np.array([2 * np.pi, 0, 0, 0]), b + np.array([0, 0, 2.0, 0])])
    chosen = cover_states(states, 0.3, 0.1, 5, stride=1)
    np.testing.assert_allclose(chosen, [a, b])                            # a covers 3 (its 2π copy too), b 2
    assert cover_states(states, 0.3, 0.1, 1, stride=1).shape == (1, 4)
    assert cover_states(np.zeros((0, 4)), 0.3, 0.1, 3).shape == (0, 4)
    with pytest.raises(ValueError, match="radius"):
        cover_states(states, 0.0, 0.1, 3)
    with pytest.raises(ValueError, match="count"):
        cover_states(states, 0.3, 0.1, -1)


def test_a_policy_trial_with_a_library_runs_the_any_start_controller(policy):
    from fl_drake.diagrams import build_swingup_diagram

    trial = policy.trial_config(learn_online=False, any_start=True)
    assert trial.library is policy.library
    assert type(build_swingup_diagram(trial).stabilizer).__name__ == "LibraryStabilizer"
    plain = policy.trial_config(learn_online=False)                   # the plan alone unless asked
    assert plain.library is None
    assert type(build_swingup_diagram(plain).stabilizer).__name__ == "TrajectoryStabilizer"
    with pytest.raises(ValueError, match="library"):
        replace(trial, library=policy.schedule)
    with pytest.raises(ValueError, match="any_start"):
        replace(policy, library=None).trial_config(any_start=True)


def test_knocked_off_balance_the_any_start_trial_swings_up_again(policy, tmp_path):
    # a −5 N·m, 0.2-s pulse on the shoulder at 3 s, while the frozen policy balances: the plan alone (its goal
    # LQR under the 6-N·m limit) loses the robot for good, the any-start controller swings it up again. Whether
    # this 2 × 2 library catches a knock is chance, pulse by pulse (measured over eight pulses, −6 … +4 N·m,
    # 0.1–0.3 s: 5 of 8 with the default entry rule, 4 of 8 with the nearest sample, not the same ones; −4 N·m ×
    # 0.2 s swung up again with the nearest sample only, −5 N·m × 0.2 s with both)
    from fl_drake.config.disturbances import Disturbances, TorquePulse
    from fl_drake.experiments import PolicyTrialConfig
    from fl_drake.experiments.pendubot_policy import run_policy_trial_config

    push = Disturbances(pulses=(TorquePulse(joint=0, time_s=3.0, width_s=0.2, amplitude=-5.0),))
    folder = str(policy.save(tmp_path / "policy"))
    plain = run_policy_trial_config(PolicyTrialConfig(policy_path=folder, disturbances=push, learn_online=False))
    assert plain["any_start"] is False and not plain["benchmark_success"]   # the library is there, not used
    summary = run_policy_trial_config(PolicyTrialConfig(policy_path=folder, disturbances=push, learn_online=False,
                                                        any_start=True))
    assert summary["any_start"] is True
    assert summary["benchmark_success"], summary["final_state"]
    bare = str(replace(policy, library=None).save(tmp_path / "bare"))
    with pytest.raises(ValueError, match="policy_path.*plan library"):
        run_policy_trial_config(PolicyTrialConfig(policy_path=bare, any_start=True))


def test_the_robustness_sweep_gives_a_plain_policy_a_library_without_writing_to_its_folder(policy, tmp_path,
                                                                                          monkeypatch):
    import fl_drake.experiments.any_start as any_start
    from fl_drake.experiments import robustness_runs

    built = []

    def fake(loaded, config, library=None):
        built.append((config, library))
        return replace(loaded, library=policy.library)

    monkeypatch.setattr(any_start, "any_start_policy", fake)
    given = replace(policy, library=None).save(tmp_path / "given")
    target = tmp_path / "out" / "policy_any_start"
    learning = dfki_learning_config(0)
    path, seconds = robustness_runs._any_start(given, target, learning, None, None)
    assert path == target and seconds is not None and built == [(learning, None)]
    assert SwingUpPolicy.load(path).library.size == policy.library.size
    assert SwingUpPolicy.load(given).library is None                       # the given folder is left as it was
    assert robustness_runs._any_start(given, target, learning, None, None) == (target, None)  # reused, not rebuilt
    assert robustness_runs._any_start(target, tmp_path / "other", learning, None, None) == (target, None)
    assert len(built) == 1
    other = replace(policy, library=None, schedule=policy.library.schedules[1]).save(tmp_path / "other_policy")
    assert robustness_runs._any_start(other, target, learning, None, None)[1] is not None  # another plan: rebuilt
    assert len(built) == 2
    with pytest.raises(ValueError, match="library"):
        robustness_runs._any_start(given, target, learning, "6 x 6", None)
