"""LibraryStabilizer: entering the sample that leaves least to do, following, goal regulator, hysteresis, bad input.

The expected commands are the TVLQR formula u = u_d − K e written out here; the expected choices follow from the
distances of hand-placed synthetic plans.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from fl_drake.controller import LibraryStabilizer, LibrarySwitchingConfig, TrajectoryStabilizer
from fl_drake.models import PendubotParameters
from fl_drake.planning import FeedbackSchedule, SwingUpLibrary
from fl_drake.planning.swingup_library import SwingUpLibraryConfig, library_start_states

GOAL = np.array([np.pi, 0.0, 0.0, 0.0])
GOAL_GAIN = np.array([[10.0, 20.0, 1.0, 2.0]])
HOME_GAIN = np.array([[-3.0, 4.0, 0.5, 0.25]])
TC = 0.01
NOMINAL = PendubotParameters()


def _schedule(start: np.ndarray, duration: float = 1.0, samples: int = 11, gain_scale: float = 1.0
              ) -> FeedbackSchedule:
    """A straight line from ``start`` to the goal copy nearest to it, u_d = 1 + τ, K = gain_scale·(1, 2, 3, 4)."""
    times = np.linspace(0.0, duration, samples)
    end = GOAL.copy()
    end[0] = np.pi if start[0] >= 0 else -np.pi
    states = start + np.outer(times / duration, end - start)
    commands = (1.0 + times)[:, None]
    gains = np.tile(gain_scale * np.array([[[1.0, 2.0, 3.0, 4.0]]]), (samples, 1, 1))
    return FeedbackSchedule(times=times, states=states, commands=commands, torques=np.zeros((samples, 1)),
                            gains=gains, goal_state=GOAL, goal_gain=GOAL_GAIN)


def _library() -> SwingUpLibrary:
    starts = np.array([[0.0, 0.0, 0.0, 0.0], [-1.5, 2.0, 0.0, 0.0]])
    return SwingUpLibrary(schedules=tuple(_schedule(s, gain_scale=1.0 + i) for i, s in enumerate(starts)),
                          starts=starts, planner_times_s=np.zeros(2), home_state=np.zeros(4), home_gain=HOME_GAIN)


def _run(system: LibraryStabilizer, ticks: list[tuple[float, np.ndarray]]) -> list[tuple[float, int, np.ndarray]]:
    """Tick by tick as a sampled loop does: fix the estimate at t_k, read the outputs, apply the tick's update."""
    context = system.CreateDefaultContext()
    port = system.get_estimated_state_input_port()
    out = []
    for t, x in ticks:
        context.SetTime(t)
        port.FixValue(context, x)
        out.append((system.get_acceleration_command_output_port().Eval(context)[0],
                    int(system.get_active_plan_output_port().Eval(context)[0]),
                    system.get_reference_state_output_port().Eval(context).copy()))
        # the tick's periodic update, as the simulator applies it after the tick's outputs
        context.SetDiscreteState(system.EvalUniquePeriodicDiscreteUpdate(context).get_vector().CopyToVector())
    return out


def test_from_a_plan_start_it_is_the_trajectory_stabilizer():
    library = _library()
    s = library.schedules[0]
    plain = TrajectoryStabilizer(s.times, s.states, s.commands, s.gains, GOAL, GOAL_GAIN, period_s=TC)
    system = LibraryStabilizer(library, period_s=TC, actuated_joint=0, nominal_parameters=NOMINAL)
    rng = np.random.default_rng(0)
    ticks = [(k * TC, s.states[0] + k * TC * (s.states[-1] - s.states[0]) + 0.02 * rng.standard_normal(4))
             for k in range(0, 40, 3)]                     # along the 1-s line, 0.02 off
    for (t, x), (u, plan, _) in zip(ticks, _run(system, ticks), strict=True):
        assert plan == 0
        assert u == pytest.approx(plain.command(t, x), abs=1e-12)


def test_enters_a_sample_of_any_plan_and_keeps_its_clock():
    library = _library()
    s = library.schedules[1]
    x = s.states[4] + np.array([0.01, -0.01, 0.05, 0.0])   # near plan 1 at τ = 0.4
    t0 = 7.0
    system = LibraryStabilizer(library, period_s=TC, actuated_joint=0, nominal_parameters=NOMINAL)
    (u, plan, ref), (u2, plan2, ref2) = _run(system, [(t0, x), (t0 + 0.1, x)])
    assert plan == 1 and plan2 == 1
    np.testing.assert_allclose(ref, s.states[4], atol=1e-12)
    K = 2.0 * np.array([1.0, 2.0, 3.0, 4.0])
    assert u == pytest.approx(1.4 - K @ (x - s.states[4]), abs=1e-12)
    np.testing.assert_allclose(ref2, s.states[5], atol=1e-9)         # the plan's clock runs from the entry
    assert u2 == pytest.approx(1.5 - K @ (x - s.states[5]), abs=1e-9)


@pytest.mark.parametrize(("beta", "tau"), [(0.0, 0.6), (1.0, 0.5), (math.inf, 0.4)])
def test_enters_the_sample_that_leaves_least_to_do(beta, tau):
    # plan 1's samples are 0.1 s and 0.259 rad apart; x sits 0.45 of the way from τ = 0.4 to 0.5, so within the entry
    # radius 0.6 lie τ = 0.2 … 0.6. Time left + β·distance: β = 0 takes τ = 0.6 (0.4 s left); β = 1 takes
    # τ = 0.5 (0.5 + 0.142 against 0.6 + 0.117 at the nearest, τ = 0.4); β = ∞ the nearest
    library = _library()
    s = library.schedules[1]
    x = s.states[4] + 0.45 * (s.states[5] - s.states[4])
    assert np.linalg.norm(x - s.states[6]) < LibrarySwitchingConfig().entry_radius
    system = LibraryStabilizer(library, period_s=TC, actuated_joint=0, nominal_parameters=NOMINAL,
                               switching=LibrarySwitchingConfig(entry_time_per_rad=beta))
    (_, plan, ref), = _run(system, [(0.0, x)])
    assert plan == 1
    np.testing.assert_allclose(ref, s.states[round(10 * tau)], atol=1e-12)


def test_goal_regulator_near_the_goal_wrapped_and_with_hysteresis():
    system = LibraryStabilizer(_library(), period_s=TC, actuated_joint=0, nominal_parameters=NOMINAL)
    near = np.array([-np.pi + 0.1, 0.05, 0.2, -0.1])      # 0.11 rad (+ velocity) from the goal, written at −π
    error = np.array([0.1, 0.05, 0.2, -0.1])
    sw = system.switching
    assert sw.enter_radius < 0.45 < sw.leave_radius - 0.05 and sw.leave_radius < 1.3
    between = np.array([np.pi - (sw.leave_radius - 0.05), 0.0, 0.0, 0.0])  # beyond enter, within leave
    far = np.array([np.pi - 1.3, 0.0, 0.0, 0.0])           # beyond leave: back to the library
    out = _run(system, [(0.0, near), (TC, between), (2 * TC, far)])
    assert out[0][1] == -1 and out[0][0] == pytest.approx(-GOAL_GAIN[0] @ error, abs=1e-12)
    assert out[1][1] == -1                                 # stays balancing inside the leave radius
    assert out[2][1] == 0                                  # plan 0's line passes through (π − 1.3, 0)


def test_plan_end_hands_over_to_the_goal_regulator():
    library = _library()
    s = library.schedules[0]
    ticks = [(0.0, s.states[0]), (0.5, s.states[5]), (1.0 + TC, GOAL + np.array([0.0, 0.0, 0.3, 0.0]))]
    out = _run(LibraryStabilizer(library, period_s=TC, actuated_joint=0, nominal_parameters=NOMINAL), ticks)
    assert [o[1] for o in out] == [0, 0, -1]
    assert out[2][0] == pytest.approx(-GOAL_GAIN[0] @ np.array([0.0, 0.0, 0.3, 0.0]), abs=1e-12)


def test_a_stray_from_the_plan_re_enters_only_when_much_nearer():
    library = _library()
    a, b = library.schedules
    drift = a.states[3] + np.array([0.3, 0.3, 0.0, 0.0])     # 0.42 from plan 0's reference: beyond track
    system = LibraryStabilizer(library, period_s=TC, actuated_joint=0, nominal_parameters=NOMINAL)
    out = _run(system, [(0.0, a.states[0]), (0.3, drift)])
    assert out[1][1] == 0                                   # no sample is nearer than half of that: kept
    jump = b.states[6]
    out = _run(system, [(0.0, a.states[0]), (0.3, jump)])
    assert out[1][1] == 1                                   # plan 1 passes right there: re-entered
    np.testing.assert_allclose(out[1][2], b.states[6], atol=1e-12)


def test_grid_starts_skip_the_goal_and_snake():
    starts = library_start_states(SwingUpLibraryConfig(starts_per_joint=4), GOAL)
    assert starts.shape == (15, 4)                             # 16 grid points, (−π, 0) is the goal
    assert not np.any(np.all(np.isclose(starts[:, :2], [-np.pi, 0.0]), axis=1))
    steps = np.max(np.abs(np.diff(starts[:, :2], axis=0)), axis=1)
    assert np.sum(steps > np.pi / 2 + 1e-12) == 1          # neighbours follow each other, but across the goal
    assert np.all(starts[:, 2:] == 0.0)


def test_library_round_trips_through_arrays():
    library = _library()
    back = SwingUpLibrary.from_arrays(library.to_arrays())
    assert back.size == 2
    for a, b in zip(library.schedules, back.schedules, strict=True):
        np.testing.assert_array_equal(a.states, b.states)
        np.testing.assert_array_equal(a.gains, b.gains)
    np.testing.assert_array_equal(back.starts, library.starts)


@pytest.mark.parametrize("joint", [0, 1])
def test_going_home_it_brakes_the_actuated_joint_while_fast(joint):
    # far from every sample: home. |q̇_a| = 6 > brake_speed 5 → u = −k_b q̇_a; |q̇| = 2.2 → the hanging LQR
    switching = LibrarySwitchingConfig(brake_speed=5.0, brake_gain=150.0)
    system = LibraryStabilizer(_library(), period_s=TC, switching=switching, actuated_joint=joint,
                               nominal_parameters=NOMINAL)
    fast, slow = np.array([2.0, -2.5, 6.0, -6.0]), np.array([2.0, -2.5, 2.0, -1.0])
    (u_fast, plan_fast, _), = _run(system, [(0.0, fast)])
    (u_slow, plan_slow, _), = _run(system, [(0.0, slow)])
    assert plan_fast == plan_slow == -2
    assert u_fast == pytest.approx(-150.0 * fast[2 + joint], abs=1e-12)
    error = slow.copy()
    error[:2] = np.remainder(error[:2] + np.pi, 2 * np.pi) - np.pi
    assert u_slow == pytest.approx(-(HOME_GAIN @ error)[0], abs=1e-12)
    never = LibraryStabilizer(_library(), period_s=TC, switching=LibrarySwitchingConfig(brake_speed=np.inf),
                               actuated_joint=0, nominal_parameters=NOMINAL)
    (u_never, _, _), = _run(never, [(0.0, fast)])
    error = fast.copy()
    error[:2] = np.remainder(error[:2] + np.pi, 2 * np.pi) - np.pi
    assert u_never == pytest.approx(-(HOME_GAIN @ error)[0], abs=1e-12)


@pytest.mark.parametrize("joint", [0, 1])
def test_with_the_actuated_joint_slow_it_sheds_through_the_coupling(joint):
    # home, |q̇| > 5 but |q̇_a| <= 5: u = −c q̇_a + κ (M_ap / M_pp) q̇_p with the double pendulum's mass matrix
    # written out here: M12 = J2 + h cos q2; M_pp = J2 (Pendubot, passive elbow) or J1 + J2 + m2 l1² + 2 h cos q2
    switching = LibrarySwitchingConfig(shed_gain=30.0, shed_damping=7.0)
    system = LibraryStabilizer(_library(), period_s=TC, switching=switching, actuated_joint=joint,
                               nominal_parameters=NOMINAL)
    x = np.array([2.0, -2.5, 0.0, 0.0])
    x[2 + joint], x[3 - joint] = 1.5, -11.0
    (u, plan, _), = _run(system, [(0.0, x)])
    p = NOMINAL
    j1, j2, h = p.I1 + p.m1 * p.lc1 ** 2, p.I2 + p.m2 * p.lc2 ** 2, p.m2 * p.l1 * p.lc2
    m12 = j2 + h * np.cos(x[1])
    m_pp = j2 if joint == 0 else j1 + j2 + p.m2 * p.l1 ** 2 + 2.0 * h * np.cos(x[1])
    assert plan == -2
    assert u == pytest.approx(-7.0 * 1.5 + 30.0 * m12 / m_pp * -11.0, rel=1e-12)
    # it draws the passive joint's energy out: −M_pa u q̇_p < 0 with the actuated joint at rest
    x[2 + joint] = 0.0
    (u0, _, _), = _run(system, [(0.0, x)])
    assert -m12 * u0 * x[3 - joint] < 0.0
    # shed_gain 0: the braking command as before
    off = LibraryStabilizer(_library(), period_s=TC, switching=LibrarySwitchingConfig(shed_gain=0.0),
                            actuated_joint=joint, nominal_parameters=NOMINAL)
    x[2 + joint] = 1.5
    (u_off, _, _), = _run(off, [(0.0, x)])
    assert u_off == pytest.approx(-200.0 * 1.5, abs=1e-12)


def test_uncovered_states_are_those_beyond_the_entry_radius():
    system = LibraryStabilizer(_library(), period_s=TC, actuated_joint=0, nominal_parameters=NOMINAL)
    s = _library().schedules[0]
    near = s.states[3] + np.array([0.3, 0.0, 2.0, 0.0])          # d = sqrt(0.09 + 0.04) = 0.36 < 0.6
    far = s.states[3] + np.array([0.0, 0.0, 0.0, 7.0])           # d >= 0.7 from this plan; the other plan farther
    wrapped = near + np.array([2.0 * np.pi, -2.0 * np.pi, 0.0, 0.0])
    np.testing.assert_array_equal(system.uncovered(np.array([near, far, wrapped])), [False, True, False])
    # a position a rounding error below a multiple of 2π (np.mod gives 2π, outside the tree's periodic box)
    tiny = np.array([-1e-17, -2.0 * np.pi - 1e-16, 0.0, 0.0])
    assert np.mod(tiny[0], 2.0 * np.pi) == 2.0 * np.pi
    assert not system.uncovered(tiny[None])[0]                   # plan 0's start, hanging at rest


def test_a_fast_state_on_a_plan_follows_it_rather_than_braking():
    # a plan through a fast state (7 rad/s at its start): entered there, its TVLQR command, not u = −k_b q̇_a
    start = np.array([0.5, 0.3, 7.0, 1.0])
    s = _schedule(start)
    library = SwingUpLibrary(schedules=(s,), starts=start[None], planner_times_s=np.zeros(1), home_state=np.zeros(4),
                             home_gain=HOME_GAIN)
    plain = TrajectoryStabilizer(s.times, s.states, s.commands, s.gains, GOAL, GOAL_GAIN, period_s=TC)
    system = LibraryStabilizer(library, period_s=TC, actuated_joint=0, nominal_parameters=NOMINAL)
    (u, plan, _), = _run(system, [(0.0, start)])
    assert plan == 0 and u == pytest.approx(plain.command(0.0, start), abs=1e-12)


def test_bad_inputs_are_named():
    with pytest.raises(ValueError, match="leave_radius"):
        LibrarySwitchingConfig(enter_radius=0.5, leave_radius=0.4)
    with pytest.raises(ValueError, match="switch_ratio"):
        LibrarySwitchingConfig(switch_ratio=0.0)
    with pytest.raises(ValueError, match="brake_speed"):
        LibrarySwitchingConfig(brake_speed=float("nan"))
    with pytest.raises(ValueError, match="brake_gain"):
        LibrarySwitchingConfig(brake_gain=-1.0)
    with pytest.raises(ValueError, match="entry_time_per_rad.*>= 0"):
        LibrarySwitchingConfig(entry_time_per_rad=-1.0)
    with pytest.raises(ValueError, match="entry_time_per_rad"):
        LibrarySwitchingConfig(entry_time_per_rad=float("nan"))
    with pytest.raises(ValueError, match="shed_gain"):
        LibrarySwitchingConfig(shed_gain=-1.0)
    with pytest.raises(ValueError, match="shed_damping"):
        LibrarySwitchingConfig(shed_damping=float("nan"))
    with pytest.raises(ValueError, match="nominal_parameters"):
        LibraryStabilizer(_library(), period_s=TC, actuated_joint=0, nominal_parameters=None)
    with pytest.raises(ValueError, match="growth_plans"):
        SwingUpLibraryConfig(growth_plans=-1)
    with pytest.raises(ValueError, match="growth_runs"):
        SwingUpLibraryConfig(growth_runs=0)
    with pytest.raises(ValueError, match="actuated_joint"):
        LibraryStabilizer(_library(), period_s=TC, actuated_joint=2, nominal_parameters=NOMINAL)
    with pytest.raises(ValueError, match="starts"):
        SwingUpLibrary(schedules=_library().schedules, starts=np.zeros((3, 4)), planner_times_s=np.zeros(2),
                       home_state=np.zeros(4), home_gain=HOME_GAIN)
    with pytest.raises(ValueError, match="schedules"):
        SwingUpLibrary(schedules=(), starts=np.zeros((0, 4)), planner_times_s=np.zeros(0), home_state=np.zeros(4),
                       home_gain=HOME_GAIN)
    with pytest.raises(ValueError, match="home_gain"):
        SwingUpLibrary(schedules=_library().schedules, starts=np.zeros((2, 4)), planner_times_s=np.zeros(2),
                       home_state=np.zeros(4), home_gain=np.zeros(4))
    with pytest.raises(ValueError, match="period_s"):
        LibraryStabilizer(_library(), period_s=0.0, actuated_joint=0, nominal_parameters=NOMINAL)
    with pytest.raises(ValueError, match="starts_per_joint"):
        SwingUpLibraryConfig(starts_per_joint=0)
    with pytest.raises(ValueError, match="min_duration_s"):
        SwingUpLibraryConfig(min_duration_s=0.0)
    with pytest.raises(ValueError, match="min_duration_s.*at most max_duration_s"):
        SwingUpLibraryConfig(min_duration_s=3.0, max_duration_s=2.0)
    with pytest.raises(ValueError, match="cost"):
        SwingUpLibraryConfig(cost="fastest")
    with pytest.raises(ValueError, match="torque_margin"):
        SwingUpLibraryConfig(torque_margin=1.0)


def test_the_tree_finds_the_brute_force_nearest_and_entry_samples():
    # random plans and queries: the periodic k-d tree against the distance written here. The last 50 queries move
    # at ~300 rad/s, beyond the tree's velocity box (the fastest sample + 100 rad/s), where the query is clipped
    # into it: the ball of entry candidates stays exact there (clipping only brings the query nearer), the
    # nearest sample is exact inside the box only
    rng = np.random.default_rng(3)
    schedules, starts = [], []
    for _ in range(4):
        start = np.r_[rng.uniform(-np.pi, np.pi, 2), 0.0, 0.0]
        s = _schedule(start, samples=30)
        s.states[1:-1, 2:] = rng.normal(0.0, 8.0, (28, 2))            # moving samples
        schedules.append(s)
        starts.append(start)
    library = SwingUpLibrary(schedules=tuple(schedules), starts=np.array(starts), planner_times_s=np.zeros(4),
                             home_state=np.zeros(4), home_gain=HOME_GAIN)
    system = LibraryStabilizer(library, period_s=TC, actuated_joint=0, nominal_parameters=NOMINAL)
    samples = np.concatenate([s.states for s in schedules])
    w = np.array([1.0, 1.0, 0.1, 0.1])
    for i in range(200):
        x = np.r_[rng.uniform(-3 * np.pi, 3 * np.pi, 2), rng.normal(0.0, 10.0 if i < 150 else 300.0, 2)]
        e = x - samples
        e[:, :2] = (e[:, :2] + np.pi) % (2 * np.pi) - np.pi
        d = np.sqrt(((e * w) ** 2).sum(axis=1))
        if i < 150:
            j, distance = system._nearest(x)
            assert distance == pytest.approx(d.min(), abs=1e-9)
        # entering within a radius: least time left + β·distance over the samples within it, written out here
        radius = d.min() + (0.5 if i < 150 else 30.0)          # the last 50: beyond the tree's velocity box
        inside = np.flatnonzero(d <= radius)
        left = np.concatenate([s.times[-1] - s.times for s in schedules])
        best = inside[np.argmin(left[inside] + system.switching.entry_time_per_rad * d[inside])]
        assert system._entry_sample(x, radius) == best
        assert system._entry_sample(x, 0.999 * d.min()) is None
