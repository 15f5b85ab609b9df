"""The acrobot (elbow actuated, shoulder passive) in the learning loop: its config, the samples and targets of its
trials, the nominal refit, the leaderboard's elbow energy, a closed-loop run, its policy and ``fl-drake acrobot``."""

from __future__ import annotations

import json
from dataclasses import fields, replace

import numpy as np
import pytest

from fl_drake.analysis import leaderboard_scores
from fl_drake.cli import build_parser
from fl_drake.cli.acrobot import config_from_args
from fl_drake.config import EstimatorConfig
from fl_drake.controller.pendubot_controller import nominal_pendubot_plant
from fl_drake.diagrams.swingup import SwingUpTrialConfig
from fl_drake.experiments import (
    AcrobotSwingUpConfig,
    OfflineLearningConfig,
    PendubotSwingUpConfig,
    SwingUpPolicy,
    run_acrobot_swingup,
    run_policy_trial,
)
from fl_drake.experiments._pendubot_records import loop_record, save_trial_csv
from fl_drake.experiments.pendubot_identification import base_parameters, refit_parameters
from fl_drake.experiments.pendubot_learning import initial_nominal_parameters
from fl_drake.experiments.pendubot_samples import (
    actuated_residual_samples,
    passive_residual_samples,
    residual_targets,
    smoothed_samples,
    trial_samples,
)
from fl_drake.models import PendubotParameters
from fl_drake.planning.residual_dynamics import ACROBOT, PendubotDynamics
from fl_drake.residual.reduced_model import ReducedActuatedModel, actuated_and_passive_indices

TC = 1e-3
SG31 = EstimatorConfig(smoothing_window=31, polyorder=3)
SG11 = EstimatorConfig(smoothing_window=11, polyorder=3)  # the acrobot's q̈ are fast: a short offline window
C0 = PendubotParameters.dfki_c0()


def _simulate(params: PendubotParameters, steps: int = 400):
    """Positions, states, elbow torques and accelerations of a semi-implicit Euler acrobot trajectory.

    v_{k+1} = v_k + Tc a(x_k, τ_k), q_{k+1} = q_k + Tc v_{k+1}: the second difference of q at k is a(x_k, τ_k).
    """
    dyn = PendubotDynamics(params, actuated_joint=ACROBOT)
    x = np.array([0.3, -0.2, 0.0, 0.0])
    q, states, torque, acceleration = [], [], [], []
    for k in range(steps):
        tau = 0.8 * np.sin(6 * k * TC) + 0.3
        xdot = dyn.state_derivative(x, tau)
        q.append(x[:2].copy())
        states.append(x.copy())
        torque.append(tau)
        acceleration.append(xdot[2:].copy())
        v = x[2:] + TC * xdot[2:]
        x = np.r_[x[:2] + TC * v, v]
    return np.array(q), np.array(states), np.array(torque), np.array(acceleration)


# ---------------------------------------------------------------------------------------------------- the config
def test_the_defaults_are_the_dfki_c0_acrobot_with_6_nm_on_the_elbow():
    config = AcrobotSwingUpConfig()
    assert isinstance(config, PendubotSwingUpConfig) and config.ACTUATED_JOINT == 1 and config.ROBOT == "acrobot"
    assert config.actuated_joint == 1 and config.trial_settings == PendubotSwingUpConfig().trial_settings
    resolved = config.resolved()
    assert resolved.true_parameters == PendubotParameters.dfki_c0() and resolved.true_parameters.torque_limit == 6.0
    assert not config.offline.passive_basis  # the "pendubot_passive" basis is the Pendubot's only
    # every other default is the Pendubot's: one loop, told which joint is actuated
    pendubot = PendubotSwingUpConfig()
    differ = {f.name for f in fields(config) if getattr(config, f.name) != getattr(pendubot, f.name)}
    assert differ == {"offline", "planning"}
    assert replace(config.offline, passive_basis=True) == pendubot.offline
    # the acrobot's plans: joint speeds within 9 rad/s, a 2.5-s horizon first (the rest the Pendubot's)
    assert config.planning == replace(pendubot.planning, horizons_s=(2.5,),
                                      planner=replace(pendubot.planning.planner, velocity_bound=9.0))
    assert pendubot.actuated_joint == 0 and pendubot.resolved().true_parameters == PendubotParameters()
    # the paper's preset and the nominal model of the loop are the acrobot's
    paper = AcrobotSwingUpConfig.paper()
    assert isinstance(paper, AcrobotSwingUpConfig) and not paper.offline.trial_data.refit_nominal
    assert initial_nominal_parameters(resolved).torque_limit == 6.0
    stated = AcrobotSwingUpConfig(nominal_parameters=C0).resolved()
    assert stated.true_parameters == C0 and initial_nominal_parameters(stated) == C0


@pytest.mark.parametrize(("make", "match"), [
    (lambda: AcrobotSwingUpConfig(offline=OfflineLearningConfig(passive_basis=True)),
     r"AcrobotSwingUpConfig.offline.passive_basis: expected False with the elbow actuated .*received True"),
    (lambda: AcrobotSwingUpConfig(true_parameters=C0, nominal_parameters=PendubotParameters()),
     r"AcrobotSwingUpConfig.nominal_parameters: expected the link lengths of true_parameters"),
    (lambda: SwingUpTrialConfig(true_parameters=C0, nominal_parameters=C0, schedule=None, actuated_joint=2),
     r"SwingUpTrialConfig.actuated_joint: expected an int in \[0, 1\], received 2"),
    (lambda: run_acrobot_swingup(PendubotSwingUpConfig()),
     r"run_acrobot_swingup.config: expected .*AcrobotSwingUpConfig"),
    (lambda: leaderboard_scores(np.arange(3.0), np.zeros((3, 4)), np.zeros(3), 0.2, 0.3, actuated_joint=2),
     r"leaderboard_scores.actuated_joint: expected 0 .* or 1 .*received 2"),
    (lambda: refit_parameters(np.zeros((60, 2)), np.zeros((60, 2)), np.zeros((60, 2)), np.zeros(60), C0,
                              actuated_joint="elbow"),
     r"refit_parameters.actuated_joint: expected 0 .* or 1 .*received 'elbow'"),
])
def test_bad_input_is_a_value_error_naming_the_field(make, match):
    with pytest.raises(ValueError, match=match):
        make()


# ---------------------------------------------------------------------------------------------------- the samples
def test_the_acrobot_samples_pair_the_elbow_torque_and_acceleration():
    q, states, torque, acceleration = _simulate(C0)
    exact = PendubotDynamics(C0, actuated_joint=ACROBOT)
    X, Y_u, Y_a = residual_targets(exact, smoothed_samples(q, torque, TC, SG11))
    inner = slice(20, -20)
    # X = (q, q̇, q̈_2): the actuated joint is the elbow
    assert np.allclose(X[inner, :2], q[inner], atol=1e-5)
    assert np.abs(X[inner, 4] - acceleration[inner, 1]).max() < 2e-3 * np.abs(acceleration[:, 1]).max()
    # exact model: nothing to learn in either residual
    assert np.abs(Y_u[inner]).max() < 1e-3 * np.abs(acceleration[:, 0]).max()
    assert np.abs(Y_a[inner]).max() < 2e-3 * np.abs(torque).max()
    # the Pendubot's layout on the acrobot's record is wrong everywhere (the torque is not on the shoulder)
    _, Y_wrong, _ = residual_targets(PendubotDynamics(C0), smoothed_samples(q, torque, TC, SG11))
    assert np.abs(Y_wrong[inner]).max() > 1.0
    # a wrong model: Y_a against the independent τ_2 − M̄ q̈_2 − n̄ of Drake's acrobot plant
    nominal = replace(C0, m2=0.8 * C0.m2, I1=1.3 * C0.I1, lc2=0.9 * C0.lc2)
    plant, context = nominal_pendubot_plant(nominal, actuated_joint=ACROBOT)
    assert [a.tolist() for a in actuated_and_passive_indices(plant)] == [[1], [0]]
    model = ReducedActuatedModel(plant, context)
    expected = np.array([tau - model.terms(x)[0][0, 0] * a[1] - model.terms(x)[1][0]
                         for x, tau, a in zip(states, torque, acceleration, strict=True)])
    wrong = PendubotDynamics(nominal, actuated_joint=ACROBOT)
    Xa, Ya = actuated_residual_samples(wrong, q, torque, TC, SG11)
    # up to the smoothing bias of SG(11, 3) on the fast q̈_2 (0.1 % of it)
    assert np.abs(expected).max() > 0.05 and np.abs(Ya[inner, 0] - expected[inner]).max() < 1e-2 * np.abs(
        expected).max()
    # Y_u = q̈_1 − q̈_1^pred(q, q̇, q̈_2) of the wrong model, with the simulation's exact accelerations
    _, Yu = passive_residual_samples(wrong, q, TC, SG11)
    predicted = np.array([wrong.passive_acceleration_prediction(x, a[1]) for x, a in zip(states, acceleration,
                                                                                          strict=True)])
    exact_u = acceleration[:, 0] - predicted
    assert np.abs(exact_u).max() > 1.0 and np.abs(Yu[inner, 0] - exact_u[inner]).max() < 2e-3 * np.abs(
        acceleration[:, 0]).max()


def test_the_refit_puts_the_acrobots_torque_on_the_elbow_row():
    q, _, torque, _ = _simulate(C0, steps=1500)
    # the discrete plant's state velocity (backward), as the loop's offline smoothing at 1 kHz
    samples = smoothed_samples(q, torque, TC, replace(SG11, sample_velocity="backward"))
    keep = slice(20, -20)
    template = replace(C0, m2=0.7 * C0.m2, lc1=1.2 * C0.lc1, I2=C0.I2 + 0.01)
    fitted = refit_parameters(samples.q[keep], samples.qd[keep], samples.qdd[keep], samples.torque[keep], template,
                              actuated_joint=ACROBOT)
    assert np.allclose(base_parameters(fitted)[:4], base_parameters(C0)[:4], rtol=2e-3)
    # the same data read as a Pendubot's (torque on the shoulder row) does not give the robot back
    wrong = refit_parameters(samples.q[keep], samples.qd[keep], samples.qdd[keep], samples.torque[keep], template)
    assert wrong is None or not np.allclose(base_parameters(wrong)[:4], base_parameters(C0)[:4], rtol=0.05)


def test_the_acrobot_board_scores_the_elbow_torque_against_the_elbow_motion():
    t = np.arange(0.0, 10.0, 0.002)
    states = np.zeros((t.size, 4))
    states[:, 0] = np.pi * np.minimum(t / 2.0, 1.0)  # the shoulder swings to the top in 2 s
    states[:, 1] = 0.1 * np.sin(t)  # the elbow moves a little
    tau = np.full(t.size, 0.5)
    elbow = leaderboard_scores(t, states, tau, 0.2, 0.3, actuated_joint=1)
    shoulder = leaderboard_scores(t, states, tau, 0.2, 0.3)
    assert elbow.energy == pytest.approx(0.5 * np.abs(np.diff(states[:, 1])).sum(), rel=1e-12)
    assert shoulder.energy == pytest.approx(0.5 * np.pi, rel=1e-9)
    assert (elbow.swingup_time, elbow.tau_cost) == (shoulder.swingup_time, shoulder.tau_cost)


def test_a_loop_record_takes_the_actuated_column_and_the_csv_puts_it_on_tau2(tmp_path):
    t = np.arange(5) * 0.002
    x = np.zeros((5, 4))
    torques = np.column_stack([np.zeros(5), np.arange(5.0)])
    assert np.array_equal(loop_record("test", t, x, torques, actuated_joint=1)[2], np.arange(5.0))
    data = np.loadtxt(save_trial_csv(tmp_path / "trajectory.csv", t, x, np.arange(5.0), actuated_joint=1),
                      delimiter=",", skiprows=1)
    assert np.array_equal(data[:, 5], np.zeros(5)) and np.array_equal(data[:, 6], np.arange(5.0))


# ---------------------------------------------------------------------------------------------------- the loop
@pytest.fixture(scope="module")
def learned():
    """Seed 0 at 30 % mismatch, two trials at most (20–60 s)."""
    reports = []
    result = run_acrobot_swingup(AcrobotSwingUpConfig(seed=0, mismatch=0.3, max_iterations=2),
                                 progress=reports.append)
    return result, reports


def test_the_loop_learns_the_acrobot_swing_up_in_two_trials(learned):
    result, reports = learned
    assert [r.robot for r in reports] == ["acrobot", "acrobot"] and reports[0].line().startswith("[acrobot]")
    first, second = result.iterations
    assert not first.success and second.success and result.iterations_to_success == 2
    assert second.benchmark_success and second.leaderboard.success
    # above the best published acrobot v2 swing-up (TVLQR 0.504, with the exact model) and the 0.55
    assert second.leaderboard.score > 0.55
    # the nominal refit on the first trial's elbow torques brought the model to the true robot
    true = base_parameters(result.true_parameters)[:4]
    assert np.abs(base_parameters(first.nominal_parameters)[:4] / true - 1.0).max() > 0.2
    assert np.abs(base_parameters(second.nominal_parameters)[:4] / true - 1.0).max() < 0.02
    summary = result.summary()
    assert (summary["robot"], summary["actuated_joint"]) == ("acrobot", 1)
    assert summary["score_v2"] == pytest.approx(second.leaderboard.score)


def test_the_trial_record_is_an_acrobots(learned):
    result, _ = learned
    record = result.iterations[1].record
    lb = result.iterations[1].leaderboard
    # the record's torque is the elbow's: on the true model, the passive (shoulder) residual of the record is ~0
    config = result.config
    samples = trial_samples(record, period_s=config.period_s, smoothing=SG31, error_limit=np.inf,
                            velocity_limit=np.inf)
    X, Y_u, Y_a = residual_targets(PendubotDynamics(result.true_parameters, actuated_joint=ACROBOT), samples)
    assert samples.size > 5000 and np.abs(X[:, 4]).max() > 20.0
    assert np.sqrt(np.mean(Y_u**2)) < 0.02 * np.sqrt(np.mean(X[:, 4] ** 2))
    assert np.sqrt(np.mean(Y_a**2)) < 0.02 * np.sqrt(np.mean(samples.torque**2))
    # the torque respects the elbow's 6 N·m, and the board's energy is Σ|Δq2 τ2| on the 2-ms grid
    assert np.abs(record.torque).max() <= 6.0 + 1e-9
    t2 = np.arange(5000) * 0.002
    q2 = np.interp(t2, record.times, record.states[:, 1])
    tau2 = record.torque[np.searchsorted(record.times, t2 + 1e-9) - 1]
    assert lb.energy == pytest.approx(np.abs(np.diff(q2) * tau2[:-1]).sum(), rel=1e-6)


def test_the_acrobot_policy_saves_loads_and_replays(learned, tmp_path):
    result, _ = learned
    policy = result.policy
    assert policy.actuated_joint == 1 and policy.learned_on == result.true_parameters
    assert policy.trial_config().actuated_joint == 1
    folder = policy.save(tmp_path / "policy")
    assert json.loads((folder / "policy.json").read_text())["actuated_joint"] == 1
    loaded = SwingUpPolicy.load(folder)
    assert loaded.settings == policy.settings and loaded.nominal_parameters == policy.nominal_parameters
    assert loaded.actuated_joint == 1
    with pytest.warns(UserWarning, match="10-s window"):
        first = run_policy_trial(policy, duration_s=1.5)
    with pytest.warns(UserWarning, match="10-s window"):
        again = run_policy_trial(loaded, duration_s=1.5)
    for name in ("states", "torque", "residual"):
        assert np.allclose(getattr(again.record, name), getattr(first.record, name), rtol=0.0, atol=1e-12)
    assert np.allclose(first.record.states, result.iterations[1].record.states[:first.record.times.size],
                       atol=1e-9)  # the policy is the successful trial's
    # a policy.json written before the acrobot is a Pendubot's
    meta = json.loads((folder / "policy.json").read_text())
    del meta["actuated_joint"]
    (folder / "policy.json").write_text(json.dumps(meta))
    assert SwingUpPolicy.load(folder).actuated_joint == 0


# ---------------------------------------------------------------------------------------------------- the CLI
def _parse(*argv: str):
    return build_parser().parse_args(["acrobot", *argv])


def test_the_cli_builds_the_acrobot_config():
    args = _parse()
    assert (args.robot, str(args.out)) == ("dfki_c0", "results/acrobot")
    config = config_from_args(args)
    default = AcrobotSwingUpConfig()
    assert isinstance(config, AcrobotSwingUpConfig) and config.true_parameters == C0
    assert config.trial_settings == default.trial_settings and config.offline == default.offline
    assert config.planning == default.planning
    paper = config_from_args(_parse("--paper", "--seed", "3", "--mismatch", "0.2"))
    assert isinstance(paper, AcrobotSwingUpConfig) and not paper.offline.trial_data.refit_nominal
    assert (paper.seed, paper.mismatch) == (3, 0.2)
    with pytest.raises(ValueError, match="AcrobotSwingUpConfig.mismatch"):
        config_from_args(_parse("--mismatch", "1.5"))


def test_the_cli_runs_the_acrobot_loop_and_writes_its_outputs(learned, tmp_path, monkeypatch, capsys):
    # the short mode: the loop is the fixture's (already run), the CLI does the rest (table, figures, files)
    from fl_drake.experiments import pendubot_learning

    result, _ = learned
    seen = []
    monkeypatch.setattr(pendubot_learning, "run_acrobot_swingup",
                        lambda config, progress=None: seen.append(config) or result)
    args = _parse("--seed", "0", "--max-iterations", "2", "--out", str(tmp_path))
    assert args.func(args) == 0
    assert isinstance(seen[0], AcrobotSwingUpConfig) and seen[0].max_iterations == 2
    metrics = json.loads((tmp_path / "metrics.json").read_text())
    assert metrics["robot"] == "acrobot" and metrics["iterations_to_success"] == 2
    assert SwingUpPolicy.load(tmp_path / "policy").actuated_joint == 1
    assert "iterations_to_success=2" in capsys.readouterr().out
