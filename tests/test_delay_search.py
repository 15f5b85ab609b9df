"""The pairing's search of an unannounced delay: the statistic, the target's switch and restart, the learner's
restart, the closed loop (an unstated delay learned as well as a stated one), and bad settings."""

from __future__ import annotations

import re
from dataclasses import replace

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from fl_drake.config import EstimatorConfig, ResidualLearningConfig
from fl_drake.config.disturbances import Disturbances
from fl_drake.config.sensing import SensingConfig
from fl_drake.experiments import IiwaTrackingConfig, run_iiwa_tracking
from fl_drake.models import add_iiwa7
from fl_drake.residual._lag_search import LagSearch
from fl_drake.residual.residual_targets import RESTART, RESTART_AND_ADD, TorqueResidualTarget
from fl_drake.residual.torque_pairing import TorquePairingConfig
from tests.test_gp_residual_learner import build_steps, make_gp, random_steps

N = 7
TC = 1e-3


def _synthetic(lag: int, ticks: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """White torques τ_j (n = 3) and accelerations q̈_j = A τ_{j−lag} (+ 1 % noise)."""
    rng = np.random.default_rng(seed)
    tau = rng.standard_normal((ticks + 20, 3))
    A = np.array([[2.0, 0.3, 0.0], [0.3, 1.5, 0.2], [0.0, 0.2, 4.0]])
    qddot = tau @ A.T
    qddot = np.roll(qddot, lag, axis=0) + 0.01 * rng.standard_normal(qddot.shape)
    return tau, qddot


@pytest.mark.parametrize("lag", [0, 2, 5])
def test_the_search_moves_to_the_lag_that_explains_the_accelerations(lag):
    search = LagSearch(3, max_extra=6, period_s=TC, memory_s=0.05, margin=0.3)
    state = search.initial()
    tau, qddot = _synthetic(lag, 200, seed=lag)
    for j in range(10, 210):
        changes = np.array([tau[j - d] - tau[j - d - 1] for d in range(7)])
        search.update(state, qddot[j], changes)
    assert LagSearch.lag(state) == lag and LagSearch.trusted(state)
    scores = search.scores(state)
    assert scores[lag] > 0.9 and np.all(np.delete(scores, lag) < 0.2)  # independent draws: ~0 elsewhere


def test_without_information_the_lag_stays_and_is_trusted():
    """Accelerations unrelated to the torques: every candidate scores about 0 (±0.05 over a 0.2-s memory), no
    switch, learning allowed."""
    search = LagSearch(3, max_extra=6, period_s=TC, memory_s=0.2, margin=0.3)
    state = search.initial()
    rng = np.random.default_rng(3)
    for _ in range(600):
        search.update(state, rng.standard_normal(3), rng.standard_normal((7, 3)))
    assert LagSearch.lag(state) == 0 and LagSearch.trusted(state)
    search.restart(state)  # a gap: statistics forgotten, lag kept, not trusted until 0.2 · memory_s again
    assert LagSearch.lag(state) == 0 and not LagSearch.trusted(state)


@pytest.fixture(scope="module")
def nominal():
    plant = MultibodyPlant(0.0)
    add_iiwa7(plant)
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


def test_the_target_switches_restarts_the_learner_and_pairs_at_the_found_lag(nominal):
    """Inputs of a plant whose accelerations answer the torque drawn ``delay`` ticks earlier: the target's
    ``estimated_delay`` becomes delay·Tc, the switch tick carries the restart flag, and the pairs after it are those
    of step ``k − lag − delay`` (Y = M̂(q)(u − q̈) + ε of that step's record)."""
    plant, context = nominal
    delay, ticks = 3, 60
    config = TorquePairingConfig(period_s=TC, lag=1, acceleration_input="commanded", max_extra_lag=5,
                                 lag_memory_s=0.02)
    target = TorqueResidualTarget(plant, context, config)
    rng = np.random.default_rng(7)
    torque = rng.uniform(-5, 5, (ticks, N))
    draws = [(rng.uniform(-1, 1, 2 * N), rng.uniform(-3, 3, N), rng.uniform(-2, 2, N)) for _ in range(ticks)]
    sim_context = target.CreateDefaultContext()
    simulator = Simulator(target, sim_context)
    flags, delays, pairs = [], [], []
    for k in range(ticks):
        j = k - 1 - delay  # the physical step of the sample read at tick k
        qddot = 0.5 * torque[j] if j >= 0 else np.zeros(N)
        target.get_sample_input_port().FixValue(sim_context, np.concatenate([np.zeros(2 * N), qddot]))
        target.get_sample_valid_input_port().FixValue(sim_context, [1.0])
        state, u, eps = draws[k]
        target.get_applied_input_port().FixValue(sim_context, np.concatenate([state, u, eps, torque[k]]))
        simulator.AdvanceTo((k + 1) * TC)
        pair = target.get_training_pair_output_port().Eval(sim_context).copy()
        flags.append(pair[-1])
        pairs.append(pair)
        delays.append(target.get_estimated_delay_output_port().Eval(sim_context)[0])
    switch = flags.index(RESTART_AND_ADD) if RESTART_AND_ADD in flags else flags.index(RESTART)
    assert delays[switch - 1] == 0.0 and delays[switch] == pytest.approx(delay * TC)
    assert target.extra_lag(sim_context) == delay
    assert all(f in (0.0, 1.0) for f in flags[:switch]) and all(f == 1.0 for f in flags[switch + 1:])
    for k in range(switch + 1, ticks):
        j = k - 1 - delay
        state, u, eps = draws[j]
        plant_context = context.Clone()
        plant.SetPositions(plant_context, state[:N])
        expected = plant.CalcMassMatrix(plant_context) @ (u - 0.5 * torque[j]) + eps
        np.testing.assert_allclose(pairs[k][:3 * N], np.concatenate([state, u]), rtol=0, atol=0)
        np.testing.assert_allclose(pairs[k][3 * N:4 * N], expected, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize(("flag", "kept"), [(RESTART, 0), (RESTART_AND_ADD, 1), (1.0, 5), (np.inf, 4)])
def test_the_learner_forgets_its_pairs_on_a_restart_flag(flag, kept):
    """Four valid pairs, then one flagged: a restart empties the dataset (and with RESTART_AND_ADD adds that pair);
    a plain valid flag adds it; an infinite flag is not a restart (the pair is not finite, so it is skipped)."""
    pairs, queries = random_steps(6, seed=5, invalid_every=100)
    pairs[4, -1] = flag
    if flag == np.inf:
        pairs[4, 0] = np.nan
    pairs[5, -1] = 0.0
    diagram, learner = build_steps(make_gp(), pairs, queries)
    simulator = Simulator(diagram)
    simulator.AdvanceTo(6 * 0.01)
    gp = learner.gp_in(learner.GetMyContextFromRoot(simulator.get_context()))
    assert gp.n_samples == kept
    if flag == RESTART_AND_ADD:
        np.testing.assert_array_equal(gp.X, pairs[[4], :2])


def test_for_estimator_searches_only_unsmoothed_samples():
    learning = ResidualLearningConfig()
    assert TorquePairingConfig.for_estimator(EstimatorConfig(), TC, learning).max_extra_lag == 10  # 10 ms at 1 ms
    assert TorquePairingConfig.for_estimator(EstimatorConfig(), 2e-3, learning).max_extra_lag == 5
    assert TorquePairingConfig.for_estimator(EstimatorConfig(smoothing_window=9), TC, learning).max_extra_lag == 0
    off = ResidualLearningConfig(max_unannounced_delay_s=0.0)
    assert TorquePairingConfig.for_estimator(EstimatorConfig(), TC, off).max_extra_lag == 0


def test_an_unannounced_delay_is_learned_as_well_as_a_stated_one():
    """iiwa task, 5 ms of measurement delay the controller is not told of: the RMS over 1.5–2 s is within 1 % of the
    run with the delay stated (measured: 1e-4) and more than 10× below the run with the search off (measured
    16–65×: its wrong pairs blow the loop up)."""
    base = IiwaTrackingConfig(controller="learned", duration_s=2.0)
    unannounced = replace(base, disturbances=Disturbances(delay_s=0.005))
    stated = run_iiwa_tracking(replace(base, sensing=SensingConfig(delay_s=0.005))).rms_error_over(1.5)[:6]
    found = run_iiwa_tracking(unannounced).rms_error_over(1.5)[:6]
    blind = run_iiwa_tracking(replace(unannounced, learning=ResidualLearningConfig(max_unannounced_delay_s=0.0)))
    np.testing.assert_allclose(found, stated, rtol=0.01)
    assert np.all(blind.rms_error_over(1.5)[:6] > 10 * stated)


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"max_extra_lag": -1}, "TorquePairingConfig.max_extra_lag: expected an int >= 0, received -1"),
    ({"lag_memory_s": 0.0}, "TorquePairingConfig.lag_memory_s: expected a finite number > 0 [s], received 0.0"),
    ({"lag_margin": 0.0}, "TorquePairingConfig.lag_margin: expected"),
    ({"lag_margin": 2.5}, "TorquePairingConfig.lag_margin: expected"),
])
def test_bad_search_settings_are_refused(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        TorquePairingConfig(**kwargs)


def test_a_negative_unannounced_delay_is_refused():
    with pytest.raises(ValueError, match=re.escape("ResidualLearningConfig.max_unannounced_delay_s: expected a "
                                                   "finite number >= 0 [s], received -0.001")):
        ResidualLearningConfig(max_unannounced_delay_s=-0.001)


def test_the_actuated_target_finds_the_delay_and_pairs_at_it():
    """The Pendubot's ε_a pairing with the search: samples whose q̈_a answers the actuation drawn ``delay`` ticks
    earlier (a continuous plant: the mean of two steps' actuations); the target's ``estimated_delay`` becomes
    delay·Tc, the switch tick carries the restart flag, and later pairs use the records of step k − 1 − delay."""
    from fl_drake.controller.pendubot_controller import nominal_pendubot_plant
    from fl_drake.models import PendubotParameters
    from fl_drake.planning.residual_dynamics import PendubotDynamics
    from fl_drake.residual.actuated_residual_target import ActuatedPairingConfig, ActuatedResidualTarget

    params = PendubotParameters()
    plant, context = nominal_pendubot_plant(params)
    delay, ticks = 4, 80
    target = ActuatedResidualTarget(plant, context, ActuatedPairingConfig(TC, 1, max_extra_lag=6, lag_memory_s=0.02))
    rng = np.random.default_rng(11)
    actuation = rng.uniform(-3, 3, ticks)
    states = rng.uniform(-1, 1, (ticks, 4))
    sim_context = target.CreateDefaultContext()
    simulator = Simulator(target, sim_context)
    flags, pairs, delays = [], [], []
    for k in range(ticks):
        j = k - 1 - delay
        qdd_a = 0.5 * (actuation[j] + actuation[j - 1]) if j >= 1 else 0.0
        target.get_sample_input_port().FixValue(sim_context, np.array([0, 0, 0, 0, qdd_a, 0.0]))
        target.get_sample_valid_input_port().FixValue(sim_context, [1.0])
        target.get_applied_state_input_port().FixValue(sim_context, states[k])
        target.get_applied_actuation_input_port().FixValue(sim_context, actuation[k:k + 1])
        target.get_acceleration_command_input_port().FixValue(sim_context, [0.0])
        target.get_applied_saturated_input_port().FixValue(sim_context, [0.0])
        simulator.AdvanceTo((k + 0.5) * TC)
        pair = target.get_training_pair_output_port().Eval(sim_context).copy()
        flags.append(pair[-1])
        pairs.append(pair)
        delays.append(target.get_estimated_delay_output_port().Eval(sim_context)[0])
        simulator.AdvanceTo((k + 1) * TC)
    switch = next(i for i, f in enumerate(flags) if f in (RESTART, RESTART_AND_ADD))
    assert delays[switch] == pytest.approx(delay * TC) and target.extra_lag(sim_context) == delay
    for k in range(switch + 1, ticks):
        j = k - 1 - delay
        m_bar, n_bar = PendubotDynamics(params).reduced_actuated_terms(states[j])
        qdd_a = 0.5 * (actuation[j] + actuation[j - 1])
        assert pairs[k][-1] == 1.0
        np.testing.assert_allclose(pairs[k][:4], states[j], rtol=0, atol=0)
        assert pairs[k][5] == pytest.approx(0.5 * (actuation[j] + actuation[j - 1]) - m_bar * qdd_a - n_bar,
                                            rel=1e-10, abs=1e-10)


def test_both_pairing_configs_search_by_the_same_rule():
    from fl_drake.residual.actuated_residual_target import ActuatedPairingConfig

    learning = ResidualLearningConfig(max_unannounced_delay_s=0.004)
    for cls in (TorquePairingConfig, ActuatedPairingConfig):
        assert cls.for_estimator(EstimatorConfig(), 2e-3, learning).max_extra_lag == 2
        assert cls.for_estimator(EstimatorConfig(smoothing_window=5), 2e-3, learning).max_extra_lag == 0
        with pytest.raises(ValueError, match=re.escape(f"{cls.__name__}.lag_margin: expected")):
            cls(lag_margin=-1.0)


def test_the_pendubot_searches_the_protocols_40_ms_and_an_older_policy_file_gets_that_default():
    """ε_a's default covers DFKI's delay sweep (0–40 ms); a policy file that predates the field (the robustness
    policy as committed before it, kept in ``tests/data``) loads with the Pendubot's default, not the shared 10 ms."""
    from pathlib import Path

    from fl_drake.experiments import SwingUpPolicy
    from fl_drake.experiments._pendubot_defaults import default_actuated_learning

    assert default_actuated_learning().max_unannounced_delay_s == 0.04
    assert ResidualLearningConfig().max_unannounced_delay_s == 0.01
    path = Path(__file__).resolve().parent / "data" / "pendubot_policy_v1"
    assert "max_unannounced_delay_s" not in (path / "policy.json").read_text()
    assert SwingUpPolicy.load(path).settings.actuated.max_unannounced_delay_s == 0.04
