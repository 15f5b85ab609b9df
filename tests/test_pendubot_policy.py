"""SwingUpPolicy: save → load → the same trial to 1e-12; the benchmark record of a policy trial; bad input."""

from __future__ import annotations

import json
import pickle
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from fl_drake.config import SensingConfig
from fl_drake.config.disturbances import Disturbances
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.experiments.pendubot_learning import nominal_parameters
from fl_drake.experiments.pendubot_policy import (
    PolicyTrialConfig,
    SwingUpPolicy,
    run_policy_trial,
    run_policy_trial_config,
)
from fl_drake.experiments.pendubot_samples import fit_offline_gp, online_actuated_gp
from fl_drake.experiments.pendubot_settings import SuccessCriteria, TrialSettings
from fl_drake.planning import PendubotDynamics, SwingUpPlanner, swing_up_feedback


@pytest.fixture(scope="module")
def policy():
    """A plan and its gains on a 30 % wrong model, an ε_a GP with data to start from and an ε_u GP (18-bit sensor)."""
    config = PendubotSwingUpConfig(sensing=SensingConfig(encoder_bits=18)).resolved()
    nominal = nominal_parameters(config.true_parameters, 0.3, 0, "signs")
    dynamics = PendubotDynamics(nominal)
    plan = SwingUpPlanner(dynamics, replace(config.planning.planner, seed=0)).plan()
    X = np.random.default_rng(0).normal(size=(40, 5))
    actuated = online_actuated_gp(config.actuated)
    actuated.add_batch(X, 0.1 * np.sin(X[:, :1]))
    passive = fit_offline_gp(config.offline.passive, X, np.cos(X[:, 1:2]), seed=0)
    return SwingUpPolicy(plan=plan, schedule=swing_up_feedback(dynamics, plan, config.planning.feedback),
                         actuated_gp=actuated, passive_gp=passive, nominal_parameters=nominal,
                         settings=config.trial_settings, learned_on=config.true_parameters)


def test_policy_round_trip_gives_the_same_trial(policy, tmp_path):
    folder = policy.save(tmp_path / "policy")
    assert sorted(p.name for p in folder.iterdir()) == ["actuated_gp.npz", "passive_gp.npz", "plan.npz",
                                                        "policy.json", "schedule.npz"]
    assert json.loads((folder / "policy.json").read_text())["format"] == "fl_drake.SwingUpPolicy"
    loaded = SwingUpPolicy.load(folder)
    assert loaded.settings == policy.settings and loaded.nominal_parameters == policy.nominal_parameters
    d = Disturbances(torque_noise_std=0.05, seed=4)
    with pytest.warns(UserWarning, match="2 s long, shorter than the benchmark's 10-s window"):
        first = run_policy_trial(policy, disturbances=d, duration_s=2.0)
    with pytest.warns(UserWarning, match="10-s window"):
        again = run_policy_trial(loaded, disturbances=d, duration_s=2.0)
    assert not first.benchmark_success and first.leaderboard.score == 0.0
    assert first.record.times.size == 2001
    for name in ("states", "torque", "residual", "measured"):
        assert np.allclose(getattr(again.record, name), getattr(first.record, name), rtol=0.0, atol=1e-12)
    assert np.abs(first.record.residual).max() > 0.0  # ε_a did act (and was learned online)


def test_policy_trial_record_is_on_the_benchmark_grid(policy):
    exact = replace(policy, actuated_gp=None)
    trial = run_policy_trial(exact, true_parameters=policy.nominal_parameters)  # the model is then exact
    assert trial.times.shape == (5000,) and trial.states.shape == (5000, 4) and trial.torques.shape == (5000,)
    assert trial.times[1] == pytest.approx(0.002) and trial.times[-1] == pytest.approx(9.998)
    assert trial.leaderboard is not None and trial.leaderboard.n_samples == 5000
    assert isinstance(trial.success, bool) and isinstance(trial.benchmark_success, bool)
    final = trial.record.states[-1]
    q1, q2 = np.mod(final[0], 2 * np.pi), np.mod(final[1] + np.pi, 2 * np.pi) - np.pi
    near = abs(q1 - np.pi) < 0.35 and abs(q2) < 0.35 and np.all(np.abs(final[2:]) < 1.0)
    assert trial.benchmark_success == near  # the benchmark's final-state criterion, written out
    assert trial.success == trial.outcome.success  # the loop's criterion, as on an IterationResult
    assert trial.success and trial.benchmark_success and trial.leaderboard.success  # an exact model swings up
    summary = trial.summary()
    assert set(summary) == {"success", "benchmark_success", "final_state", "duration_s", "leaderboard"}
    assert not hasattr(trial, "success_strict")
    strict = replace(exact, settings=replace(exact.settings, criteria=SuccessCriteria(position_tolerance=1e-9)))
    assert not run_policy_trial(strict, true_parameters=policy.nominal_parameters).success  # the policy's criteria


def test_policy_trial_config_is_picklable_and_runs(policy, tmp_path):
    folder = policy.save(tmp_path / "p")
    config = PolicyTrialConfig(policy_path=str(folder), duration_s=1.0)
    assert pickle.loads(pickle.dumps(config)) == config
    with pytest.warns(UserWarning, match="10-s window"):
        summary = run_policy_trial_config(config)
    assert summary["duration_s"] == pytest.approx(1.0)
    json.dumps(summary)


def test_bad_input_is_rejected(policy, tmp_path):
    with pytest.raises(ValueError, match="PolicyTrialConfig.duration_s"):
        PolicyTrialConfig(policy_path="p", duration_s=0.0)
    with pytest.raises(ValueError, match="policy"):
        run_policy_trial("policy")
    with pytest.raises(ValueError, match="path"):
        SwingUpPolicy.load(tmp_path / "missing")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "policy.json").write_text(json.dumps({"format": "other", "version": 1}))
    with pytest.raises(ValueError, match="format"):
        SwingUpPolicy.load(tmp_path / "other")
    with pytest.raises(ValueError, match="TrialSettings.period_s"):
        SwingUpPolicy(policy.plan, policy.schedule, None, None, policy.nominal_parameters,
                      settings=TrialSettings(period_s=-1.0))
    with pytest.raises(ValueError, match="SwingUpPolicy.settings"):
        SwingUpPolicy(policy.plan, policy.schedule, None, None, policy.nominal_parameters, settings=None)
    with pytest.raises(TypeError):
        run_policy_trial(policy, policy.nominal_parameters)  # keyword arguments after the policy


def test_a_policy_saved_by_the_previous_release_loads():
    # the robustness benchmark's policy as committed before the criteria were saved (a copy: that one is re-learned)
    folder = Path(__file__).resolve().parent / "data" / "pendubot_policy_v1"
    meta = json.loads((folder / "policy.json").read_text())
    assert "criteria" not in meta  # written before the criteria were saved: the defaults apply
    loaded = SwingUpPolicy.load(folder)
    assert loaded.settings.criteria == SuccessCriteria() and loaded.settings.period_s == meta["period_s"]
