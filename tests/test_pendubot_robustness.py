"""The Pendubot robustness grids: the benchmark's conditions and values, the summariser, a 2-point sweep."""

from __future__ import annotations

import json
import pickle
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np
import pytest

from fl_drake.config.disturbances import dfki_coulomb_friction
from fl_drake.experiments.pendubot_config import PendubotSwingUpConfig
from fl_drake.experiments.pendubot_learning import nominal_parameters
from fl_drake.experiments.pendubot_policy import SwingUpPolicy
from fl_drake.experiments.pendubot_robustness import (
    CONDITIONS,
    RobustnessPoint,
    condition_disturbances,
    robustness_points,
    run_robustness_point,
    summarize_robustness,
)
from fl_drake.models import PendubotParameters
from fl_drake.planning import PendubotDynamics, SwingUpPlanner, swing_up_feedback
from fl_drake.reporting.pendubot import robustness_table
from fl_drake.robustness import run_sweep


def test_grid_has_the_benchmarks_conditions_and_values():
    points = robustness_points("online", policy_path="policy")
    assert len(points) == 12 * 21 + 50  # 12 swept conditions × 21 values + 50 pulse runs
    by = {c: [p for p in points if p.condition == c] for c in CONDITIONS}
    assert np.allclose([p.value for p in by["m2"]], np.linspace(0.75, 1.25, 21))
    assert by["m2"][0].trial.disturbances.plant_scaling == {"m2": 0.75}
    assert by["torque_response"][-1].trial.disturbances.torque_response == 2.0
    assert by["delay"][-1].trial.disturbances.delay_s == pytest.approx(0.04)
    assert by["rotor_inertia"][-1].trial.disturbances.rotor_inertia == pytest.approx(1e-4)
    assert by["velocity_noise"][-1].trial.disturbances.velocity_noise_std == pytest.approx(0.5)
    assert all(p.trial.learn_online for p in points)
    pulses = [p.trial.disturbances.pulses for p in by["pulses"]]
    assert len({pp for pp in pulses}) == 50 and all(len(pp) == 3 and {q.joint for q in pp} == {0} for pp in pulses)
    assert all(0.05 <= q.width_s <= 0.1 and 0.5 <= abs(q.amplitude) <= 5.0 for pp in pulses for q in pp)
    frozen = robustness_points("frozen", policy_path="policy", conditions=("damping",), num_values=3)
    assert [p.trial.learn_online for p in frozen] == [False] * 3
    assert [p.trial.disturbances.damping for p in frozen] == pytest.approx([-0.1, 0.0, 0.1])
    assert not any(p.trial.any_start for p in (*points, *frozen))           # the plan alone
    for variant, online in (("online_any_start", True), ("frozen_any_start", False)):
        twins = robustness_points(variant, policy_path="policy", conditions=("damping",), num_values=3)
        assert [(p.trial.learn_online, p.trial.any_start) for p in twins] == [(online, True)] * 3
        assert [p.trial.disturbances for p in twins] == [p.trial.disturbances for p in frozen]


def test_relearn_points_carry_the_learning_config_and_pickle():
    base = PendubotSwingUpConfig(true_parameters=PendubotParameters.dfki_c0(), mismatch=0.3)
    points = robustness_points("relearn", learning=base, conditions=("coulomb_friction",), num_values=2)
    assert [p.learning.disturbances.coulomb_friction for p in points] == [dfki_coulomb_friction(-0.2),
                                                                       dfki_coulomb_friction(0.2)]
    assert points[0].learning.true_parameters == base.true_parameters
    assert pickle.loads(pickle.dumps(points)) == points


def test_summary_counts_fractions_and_errors():
    records = [{"condition": "m2", "success": True}, {"condition": "m2", "success": False},
               {"condition": "delay", "success": True, "iterations_to_success": 2}]
    summary = summarize_robustness(records)
    assert summary["fractions"] == {"m2": 0.5, "delay": 1.0}
    assert summary["score"] == pytest.approx(0.75) and summary["trials"] == {"delay": [2]}
    table = robustness_table({"online": summary})
    assert "| m2 | 0.500 (1/2) |" in table and "| **mean (score)** | 0.75 |" in table


def test_bad_input_is_rejected():
    with pytest.raises(ValueError, match="variant"):
        robustness_points("maybe", policy_path="p")
    with pytest.raises(ValueError, match="policy_path"):
        robustness_points("online")
    with pytest.raises(ValueError, match="condition"):
        condition_disturbances("wind", 1.0)
    with pytest.raises(ValueError, match="RobustnessPoint"):
        RobustnessPoint("relearn", "m2", 1.0)


def test_a_reduced_sweep_runs_and_summarises(tmp_path):
    config = PendubotSwingUpConfig().resolved()
    nominal = nominal_parameters(config.true_parameters, 0.3, 0, "signs")
    dynamics = PendubotDynamics(nominal)
    plan = SwingUpPlanner(dynamics, replace(config.planning.planner, seed=0)).plan()
    policy = SwingUpPolicy(plan=plan, schedule=swing_up_feedback(dynamics, plan, config.planning.feedback),
                           actuated_gp=None, passive_gp=None, nominal_parameters=nominal,
                           settings=config.trial_settings)
    folder = policy.save(tmp_path / "policy")
    points = [replace(p, trial=replace(p.trial, duration_s=0.3))
              for p in robustness_points("frozen", policy_path=str(folder), conditions=("torque_noise",),
                                         num_values=2)]
    with ThreadPoolExecutor(1) as pool, pytest.warns(UserWarning, match="0.3 s long, shorter than the benchmark"):
        records = run_sweep(points, executor=pool, progress=False, runner=run_robustness_point,
                            results=tmp_path / "sweep.jsonl")
    assert all(r.ok for r in records), [r.error for r in records]
    assert [r.result["value"] for r in records] == [0.0, 1.1]
    # the score counts the benchmark's criterion of each trial
    assert all(r.result["success"] is r.result["trial"]["benchmark_success"] for r in records)
    summary = summarize_robustness(records)
    assert summary["fractions"] == {"torque_noise": 0.0}  # 0.3 s is no swing-up
    json.dumps(summary)
