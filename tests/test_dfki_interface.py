"""DFKI's controller interface: DfkiPendubotController's clock (grid, gaps, refusals), convention and CSV layout.

The committed DFKI policy (1 ms) is driven through ``get_control_output_`` and compared with a ControllerLoop of the
same policy stepped directly: the interface adds nothing to the torques, restarts after a gap as a fresh loop at
that time would, and learns nothing from what it refuses.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fl_drake.controller import ControllerLoop, build_pendubot_controller
from fl_drake.experiments import SwingUpPolicy
from fl_drake.experiments.pendubot_session import loop_record
from fl_drake.interfaces.dfki import DfkiPendubotController, save_trial_csv

POLICY = Path(__file__).resolve().parent / "data" / "pendubot_policy_v1"  # DFKI C.0's robustness policy, v1
DT = 1e-3


@pytest.fixture(scope="module")
def policy() -> SwingUpPolicy:
    return SwingUpPolicy.load(POLICY)


def _positions(k: int) -> np.ndarray:
    """A smooth made-up measurement at step k (the controller does not care whether it is physical)."""
    t = k * DT
    return np.array([0.3 * np.sin(2.0 * t), -0.2 * np.sin(3.0 * t)])


def _state(k: int) -> np.ndarray:
    return np.r_[_positions(k), np.nan, np.nan]  # velocities are not used: NaN is accepted


def _samples(controller: DfkiPendubotController) -> int:
    return controller.loop.controller.gp(controller.loop.context).n_samples


def test_the_interface_gives_the_loops_torques_on_a_float_clock_from_any_origin(policy):
    controller = DfkiPendubotController(policy, dt=DT)
    loop = ControllerLoop(build_pendubot_controller(policy, learn_online=True))
    controller.init_()
    loop.reset(_positions(0), 0.0)
    t = 0.37  # the caller's first time: the plan's t = 0
    for k in range(300):
        tau = controller.get_control_output_(_state(k), t)
        expected = loop.step(k * DT, _positions(k))
        assert tau.shape == (2,) and tau[1] == 0.0
        assert tau[0] == expected[0]
        t += DT  # a float sum of steps
    assert _samples(controller) > 0 and _samples(controller) == loop.controller.gp(loop.context).n_samples
    assert controller.restarts == 0


def test_refused_times_and_states_are_named_and_learn_nothing(policy):
    controller = DfkiPendubotController(policy, dt=DT)
    reference = DfkiPendubotController(policy, dt=DT)
    controller.init_()
    reference.init_()
    for k in range(100):
        controller.get_control_output_(_state(k), k * DT)
        reference.get_control_output_(_state(k), k * DT)
    before = _samples(controller)
    t_next = 100 * DT
    for x, t, match in [
        (_state(100), 99 * DT, r"get_control_output_\.t: expected 0\.1 s or later"),  # behind (a repeated call)
        (_state(100), t_next + 0.4 * DT, r"get_control_output_\.t: expected a time on the 0\.001-s grid"),
        (_state(100), None, r"get_control_output_\.t: expected the caller's finite time"),
        (_state(100), float("nan"), r"get_control_output_\.t"),
        (_positions(100), t_next, r"get_control_output_\.x: expected a state .* of shape \(4,\)"),
        (np.array([np.nan, 0.0, 0.0, 0.0]), t_next, r"get_control_output_\.x: expected finite positions"),
    ]:
        with pytest.raises(ValueError, match=match):
            controller.get_control_output_(x, t)
    assert _samples(controller) == before
    # within 1e-6 s of the grid point is that grid point; the refused calls changed nothing
    for k in range(100, 150):
        jitter = 9e-7 if k % 2 else -9e-7
        tau = controller.get_control_output_(_state(k), k * DT + jitter)
        assert tau[0] == reference.get_control_output_(_state(k), k * DT)[0]
    assert _samples(controller) == _samples(reference)


def test_a_gap_restarts_from_the_measured_state_and_learns_nothing_across_it(policy):
    frozen = DfkiPendubotController(policy, dt=DT, learn_online=False)
    frozen.init_()
    for k in range(200):
        frozen.get_control_output_(_state(k), 1.0 + k * DT)
    # the controller was off for 0.25 s; it restarts as a fresh loop at that time of the plan would
    fresh = ControllerLoop(build_pendubot_controller(policy, learn_online=False))
    fresh.reset(_positions(450), 450 * DT)
    for k in range(450, 500):
        assert frozen.get_control_output_(_state(k), 1.0 + k * DT)[0] == fresh.step(k * DT, _positions(k))[0]
    assert frozen.restarts == 1
    learning = DfkiPendubotController(policy, dt=DT)
    pair = learning.loop.controller.get_output_port("training_pair")
    for k in range(200):
        learning.get_control_output_(_state(k), k * DT)
    before = _samples(learning)
    lag = policy.settings.estimator.lag  # no pair spans the gap: the estimator's window refills first
    for k in range(450, 451 + lag):
        learning.get_control_output_(_state(k), k * DT)
        assert pair.Eval(learning.loop.context)[-1] == 0.0 and _samples(learning) == before
    assert learning.restarts == 1


def test_reset_keeps_what_was_learned_and_init_starts_from_the_policy(policy):
    # the made-up measurements do not answer the torques, so the delay search would trust no lag and learn nothing
    settings = policy.settings
    policy = replace(policy, settings=replace(settings, actuated=replace(settings.actuated,
                                                                         max_unannounced_delay_s=0.0)))
    controller = DfkiPendubotController(policy, dt=DT)
    initial = _samples(controller)
    for k in range(200):
        controller.get_control_output_(_state(k), k * DT)
    learned = _samples(controller)
    assert learned > initial
    controller.reset_()
    controller.get_control_output_(_state(0), 42.0)  # a new origin: the plan starts again
    assert _samples(controller) == learned and controller.restarts == 0
    controller.init_()
    controller.get_control_output_(_state(0), 0.0)
    assert _samples(controller) == initial


def test_a_policy_of_another_period_or_another_object_is_refused(policy):
    with pytest.raises(ValueError, match=r"DfkiPendubotController\.dt: expected the policy's control period 0\.001 s"):
        DfkiPendubotController(policy)  # dt = 0.002 by default: DFKI's benchmark
    with pytest.raises(ValueError, match=r"DfkiPendubotController\.policy_or_session: expected a SwingUpPolicy or"):
        DfkiPendubotController("policy", dt=DT)
    with pytest.raises(ValueError, match=r"DfkiPendubotController\.dt: expected a finite number > 0"):
        DfkiPendubotController(policy, dt=0.0)


def test_trial_csv_has_dfkis_layout(tmp_path):
    n = 6
    times = np.arange(n + 1) * 0.002  # DFKI's Simulator.simulate: N + 1 times and states, N torques
    states = np.column_stack([times, 0.1 - times, np.ones(n + 1), -np.ones(n + 1)])  # consistent velocities
    torques = np.column_stack([np.linspace(0.5, 1.0, n), np.zeros(n)])
    path = save_trial_csv(tmp_path / "trajectory.csv", times, states, torques)
    lines = path.read_text().splitlines()
    assert lines[0] == "time,pos1,pos2,vel1,vel2,tau1,tau2" and len(lines) == n + 1
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_allclose(data[:, 0], times[:n])
    np.testing.assert_allclose(data[:, 1:5], states[:n])
    np.testing.assert_allclose(data[:, 5], torques[:, 0])
    assert np.all(data[:, 6] == 0.0)
    # positions only: central-difference velocities
    t, x, u = loop_record("test", times[:n], states[:n, :2], torques[:, 0])
    np.testing.assert_allclose(x[:, 2:], states[:n, 2:], atol=1e-9)


@pytest.mark.parametrize(("times", "positions", "torques", "match"), [
    (np.arange(5) * 0.002, np.zeros((4, 2)), np.zeros(5), r"test\.positions: expected an array of shape \(5, 2\)"),
    (np.arange(5) * 0.002, np.zeros((5, 3)), np.zeros(5), r"test\.positions"),
    (np.arange(5) * 0.002, np.zeros((5, 2)), np.zeros(3), r"test\.torques: expected an array of shape \(5,\)"),
    (np.array([0.0, 0.002, 0.002, 0.004]), np.zeros((4, 2)), np.zeros(4), r"test\.times: expected strictly"),
    (np.array([0.0, 0.002, 0.006, 0.008]), np.zeros((4, 2)), np.zeros(4), r"test\.times: expected one sample every"),
    (np.arange(4) * 0.002, np.full((4, 2), np.nan), np.zeros(4), r"test\.positions: expected finite values"),
])
def test_a_record_in_no_known_layout_is_refused_by_name(times, positions, torques, match):
    with pytest.raises(ValueError, match=match):
        loop_record("test", times, positions, torques, 0.002)
