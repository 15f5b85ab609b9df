"""TorqueResidualTarget: the pair of step k − lag from step-indexed records, with inputs that change every tick.

Every input is drawn afresh at every tick, so a record of the wrong step (k, k − lag ± 1) gives another value: the
expected pair is formed here from the drawn values of the right steps and the formula of paper eq. (10), averaged
over the estimator's window as the module docstring states (Y = M̂(q)(ū − q̈) + ε̄, ū, ε̄ = Σ w_j u_j, Σ w_j ε_j).
"""

from __future__ import annotations

import re

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.analysis import Simulator

from fl_drake.config import EstimatorConfig, ResidualLearningConfig
from fl_drake.models import add_iiwa7
from fl_drake.perturbation import perturb_inertial_parameters
from fl_drake.residual.inertia_error_estimate import InertiaErrorEstimate
from fl_drake.residual.residual_targets import TorqueResidualTarget
from fl_drake.residual.torque_pairing import TorquePairingConfig

N = 7
TC = 1e-3
LIMITS = np.array([176.0, 176.0, 110.0, 110.0, 110.0, 40.0, 40.0])  # the iiwa 7's effort limits [N·m]


@pytest.fixture(scope="module")
def nominal():
    plant = MultibodyPlant(0.0)
    add_iiwa7(plant)
    plant.Finalize()
    context = plant.CreateDefaultContext()
    perturb_inertial_parameters(plant, context, 0.2, 5, distribution="signs")
    return plant, context


def _draws(ticks: int, seed: int = 0, saturate_at: int | None = None) -> list[dict[str, np.ndarray]]:
    rng = np.random.default_rng(seed)
    draws = []
    for k in range(ticks):
        requested = rng.uniform(-0.5, 0.5, N) * LIMITS
        if k == saturate_at:
            requested[5] = 1.01 * LIMITS[5]
        draws.append({"sample": rng.uniform(-1, 1, 3 * N), "applied_state": rng.uniform(-1, 1, 2 * N),
                      "applied_acceleration": rng.uniform(-3, 3, N), "applied_correction": rng.uniform(-2, 2, N),
                      "requested_force": requested, "sample_valid": np.array([1.0])})
    return draws


def _simulate(target: TorqueResidualTarget, draws: list[dict[str, np.ndarray]]) -> list[tuple]:
    """Inputs of tick k fixed before the update at t_k; returns (X, Y, valid) held after each tick."""
    context = target.CreateDefaultContext()
    simulator = Simulator(target, context)
    held = []
    for k, d in enumerate(draws):
        target.get_sample_input_port().FixValue(context, d["sample"])
        target.get_sample_valid_input_port().FixValue(context, d["sample_valid"])
        target.get_applied_input_port().FixValue(context, np.concatenate(
            [d["applied_state"], d["applied_acceleration"], d["applied_correction"], d["requested_force"]]))
        simulator.AdvanceTo((k + 1) * TC)  # handles the update at t_k
        pair = target.get_training_pair_output_port().Eval(context).copy()
        held.append((pair[:3 * N], pair[3 * N:4 * N], pair[4 * N:]))
    return held


def _mass_matrix(nominal, q):
    plant, context = nominal
    c = context.Clone()
    plant.SetPositions(c, q)
    return plant.CalcMassMatrix(c)


@pytest.mark.parametrize(("estimator", "acceleration_input", "state_source", "delay"), [
    (EstimatorConfig(), "commanded", "applied", 0),
    (EstimatorConfig(), "measured", "sample", 0),
    (EstimatorConfig(smoothing_window=5), "commanded", "applied", 0),
    (EstimatorConfig(smoothing_window=9), "measured", "applied", 2),
])
def test_pair_of_step_k_minus_lag_with_the_window_average(nominal, estimator, acceleration_input, state_source,
                                                          delay):
    learning = ResidualLearningConfig(acceleration_input=acceleration_input, state_source=state_source,
                                      max_unannounced_delay_s=0.0,  # the stated lag alone (the search: below)
                                      inertia_memory_s=0.0)  # the plain pair (Y − ΔM̂ q̈: test below)
    config = TorquePairingConfig.for_estimator(estimator, TC, learning, delay_steps=delay)
    lag = estimator.lag + delay
    assert config.lag == lag
    # Weights of the steps k − lag − m … k − lag + m (oldest first): the SG q̈ written on second differences.
    weights = {1: [1.0], 3: [2 / 7, 3 / 7, 2 / 7]}.get(estimator.history_length - 2)
    if weights is not None:
        np.testing.assert_allclose(config.acceleration_weights, weights, rtol=1e-12)
    w = np.asarray(config.acceleration_weights)
    m = w.size // 2
    target = TorqueResidualTarget(*nominal, config)
    draws = _draws(30, seed=estimator.history_length + delay)
    held = _simulate(target, draws)
    first = lag + m  # the first tick whose window of records is complete
    for k, (X, Y, valid) in enumerate(held):
        if k < first:
            assert valid[0] == 0.0 and not X.any() and not Y.any()
            continue
        j = k - lag
        steps = range(j - m, j + m + 1)
        u_bar = sum(wi * draws[s]["applied_acceleration"] for wi, s in zip(w, steps, strict=True))
        eps_bar = sum(wi * draws[s]["applied_correction"] for wi, s in zip(w, steps, strict=True))
        sample = draws[k]["sample"]
        state = draws[j]["applied_state"] if state_source == "applied" else sample[:2 * N]
        qddot = sample[2 * N:]
        acceleration = qddot if acceleration_input == "measured" else draws[j]["applied_acceleration"]
        assert valid[0] == 1.0
        np.testing.assert_array_equal(X, np.concatenate((state, acceleration)))
        np.testing.assert_allclose(Y, _mass_matrix(nominal, state[:N]) @ (u_bar - qddot) + eps_bar,
                                   rtol=1e-12, atol=1e-12)


def test_one_port_layout(nominal):
    """Inputs ``sample`` (3n), ``sample_valid`` (1), ``applied`` (5n); outputs ``training_pair`` (4n + 1) and
    ``estimated_delay`` (1)."""
    target = TorqueResidualTarget(*nominal)
    inputs = {target.get_input_port(i).get_name(): target.get_input_port(i).size()
              for i in range(target.num_input_ports())}
    outputs = {target.get_output_port(i).get_name(): target.get_output_port(i).size()
               for i in range(target.num_output_ports())}
    assert inputs == {"sample": 3 * N, "sample_valid": 1, "applied": 5 * N}
    assert outputs == {"training_pair": 4 * N + 1, "estimated_delay": 1}
    assert target.get_applied_input_port().get_name() == "applied"
    assert target.get_sample_input_port().get_name() == "sample"
    assert target.get_sample_valid_input_port().get_name() == "sample_valid"
    assert target.get_training_pair_output_port().get_name() == "training_pair"
    assert target.records.depth == target.config.lag + 1
    assert target.config == TorquePairingConfig()


def test_a_clipped_step_invalidates_the_pairs_whose_window_holds_it(nominal):
    estimator = EstimatorConfig(smoothing_window=5)  # lag 2, window of steps k − 3 … k − 1 (no lag search)
    learning = ResidualLearningConfig(inertia_memory_s=0.0)  # valid = 1 exactly (no ΔM̂ restarts)
    target = TorqueResidualTarget(*nominal, TorquePairingConfig.for_estimator(estimator, TC, learning))
    clipped = 10
    held = _simulate(target, _draws(20, saturate_at=clipped))
    valid = np.array([h[2][0] for h in held])
    np.testing.assert_array_equal(np.flatnonzero(valid == 0.0), [0, 1, 2, clipped + 1, clipped + 2, clipped + 3])
    keep = TorqueResidualTarget(*nominal, TorquePairingConfig.for_estimator(
        estimator, TC, ResidualLearningConfig(skip_saturated=False, inertia_memory_s=0.0)))
    assert all(h[2][0] == 1.0 for h in _simulate(keep, _draws(20, saturate_at=clipped))[3:])


def test_an_invalid_sample_gives_an_invalid_zero_pair(nominal):
    target = TorqueResidualTarget(*nominal, TorquePairingConfig(period_s=TC))
    draws = _draws(6)
    draws[4]["sample_valid"] = np.array([0.0])
    held = _simulate(target, draws)
    assert [h[2][0] for h in held] == [0.0, 1.0, 1.0, 1.0, 0.0, 1.0]
    assert not held[4][0].any() and not held[4][1].any()


def test_outputs_are_held_state_without_feedthrough(nominal):
    target = TorqueResidualTarget(*nominal)
    for i in range(target.num_input_ports()):
        for j in range(target.num_output_ports()):
            assert not target.HasDirectFeedthrough(i, j)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"lag": 0}, "TorquePairingConfig.lag: expected an int >= 1, received 0"),
        ({"period_s": -1e-3}, "TorquePairingConfig.period_s: expected a finite number > 0 [s], received -0.001"),
        ({"period_s": "1e-3"}, "TorquePairingConfig.period_s: expected a finite number > 0 [s], received '1e-3'"),
        ({"state_source": "estimate"}, "TorquePairingConfig.state_source: expected one of ('applied', 'sample'), "
                                       "received 'estimate'"),
        ({"acceleration_input": "filtered"}, "TorquePairingConfig.acceleration_input: expected one of "
                                             "('measured', 'commanded'), received 'filtered'"),
        ({"skip_saturated": 1}, "TorquePairingConfig.skip_saturated: expected a bool, received 1"),
        ({"acceleration_weights": (0.5, 0.5)}, "TorquePairingConfig.acceleration_weights: expected an odd number "
                                               "2m + 1 of weights with m < lag = 1, received (0.5, 0.5)"),
        ({"lag": 1, "acceleration_weights": (0.2, 0.6, 0.2)}, "TorquePairingConfig.acceleration_weights: expected "
                                                              "an odd number 2m + 1 of weights with m < lag = 1, "
                                                              "received (0.2, 0.6, 0.2)"),
    ],
)
def test_bad_config_raises(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        TorquePairingConfig(**kwargs)


def test_bad_for_estimator_arguments_raise():
    learning = ResidualLearningConfig()
    with pytest.raises(ValueError, match=re.escape("TorquePairingConfig.for_estimator.delay_steps: expected an int "
                                                   ">= 0, received -1")):
        TorquePairingConfig.for_estimator(EstimatorConfig(), TC, learning, delay_steps=-1)
    with pytest.raises(ValueError, match=re.escape("TorquePairingConfig.for_estimator.estimator: expected")):
        TorquePairingConfig.for_estimator({}, TC, learning)


def test_bad_plant_and_config_raise():
    with pytest.raises(ValueError, match="plant: expected a finalized"):
        TorqueResidualTarget(MultibodyPlant(0.0))
    plant = MultibodyPlant(0.0)
    add_iiwa7(plant)
    plant.Finalize()
    with pytest.raises(ValueError, match="TorqueResidualTarget.config"):
        TorqueResidualTarget(plant, None, {"lag": 1})


# ---------------------------------------------------------------------------------------------- the inertia error
def _batch_inertia_error(ys, accs, steps, forget, ridge, scale):
    """Independent computation of InertiaErrorEstimate: the weighted least squares of vec(D⁻¹ d_y) =
    (d̃_aᵀ ⊗ 𝟙) 𝒟 γ over the second differences of consecutive steps (𝒟 the duplication matrix of the symmetric Γ,
    d̃_a = D d_a), with the ridge ρ Σ_{i<=j} (D_i D_j γ_ij)², then ΔM̂ = D Γ D with Γ's negative eigenvalues clipped."""
    n = ys.shape[1]
    pairs = [(i, j) for i in range(n) for j in range(i, n)]
    dup = np.zeros((n * n, len(pairs)))  # vec (column-major) of the symmetric matrix from its upper triangle
    for col, (i, j) in enumerate(pairs):
        dup[j * n + i, col] = dup[i * n + j, col] = 1.0
    normal, rhs = np.zeros((len(pairs),) * 2), np.zeros(len(pairs))
    for k in range(2, len(steps)):
        if steps[k] - steps[k - 2] != 2:
            continue
        d_y = (ys[k] - 2 * ys[k - 1] + ys[k - 2]) / scale
        d_a = (accs[k] - 2 * accs[k - 1] + accs[k - 2]) * scale
        design = np.kron(d_a[None, :], np.eye(n)) @ dup
        normal, rhs = forget * normal + design.T @ design, forget * rhs + design.T @ d_y
    weights = np.array([(scale[i] * scale[j]) ** 2 for i, j in pairs])
    gamma_upper = np.linalg.solve(normal + ridge * np.diag(weights), rhs)
    gamma = (dup @ gamma_upper).reshape(n, n, order="F")
    values, vectors = np.linalg.eigh(gamma)
    return np.diag(scale) @ ((vectors * np.maximum(values, 0.0)) @ vectors.T) @ np.diag(scale)


def _inertia_stream(n_steps, delta_m, seed=1, gap_at=None):
    """Y_j = ΔM a_j + g_j with g linear in j (its second difference is zero); a gap skips one step index."""
    rng = np.random.default_rng(seed)
    n = delta_m.shape[0]
    steps = np.arange(n_steps) + (np.arange(n_steps) >= gap_at if gap_at is not None else 0)
    accs = rng.normal(0.0, 2.0, (n_steps, n))
    offset, slope = rng.normal(size=n), rng.normal(size=n)
    ys = accs @ delta_m.T + offset + np.outer(steps, slope) * 1e-3
    return ys, accs, steps


@pytest.mark.parametrize("gap_at", [None, 37])
def test_inertia_error_estimate_is_the_forgetting_ridge_solution(gap_at):
    """Fixed pairs: the estimate equals the independent batch computation; with strong excitation it is ΔM."""
    n = 3
    rng = np.random.default_rng(0)
    root = rng.normal(size=(n, n))
    delta_m = root @ root.T + 0.1 * np.eye(n)  # positive definite: nothing to clip
    ys, accs, steps = _inertia_stream(80, delta_m, gap_at=gap_at)
    mass = np.diag([2.0, 0.5, 0.01]) + 0.001  # a heavy, a light and a very light joint: D scales the unknowns
    estimate = InertiaErrorEstimate(n, TC, memory_s=0.05, excitation=0.5, solve_every=1)
    state = estimate.initial()
    for y, a, k in zip(ys, accs, steps, strict=True):
        estimate.update(state, int(k), y, a, mass)
    assert state[4] == 0.0 and state[5] == len(steps) - 2 - (gap_at is not None) * 2  # no jump, all accepted
    expected = _batch_inertia_error(ys, accs, steps, estimate.forget, estimate.ridge, np.sqrt(np.diag(mass)))
    np.testing.assert_allclose(estimate.theta(state), expected, rtol=1e-9, atol=1e-12)
    assert estimate.ridge == pytest.approx(0.25 / (1.0 - np.exp(-TC / 0.05)))
    np.testing.assert_allclose(estimate.theta(state), delta_m, rtol=0.05, atol=0.05)  # the slope, not g


def test_inertia_error_estimate_leaves_out_a_jump_of_the_regime():
    """A step of Y that no acceleration explains (a payload attached) is left out: the estimate stays ΔM."""
    n = 2
    delta_m = np.array([[0.6, 0.1], [0.1, 0.3]])
    ys, accs, steps = _inertia_stream(300, delta_m, seed=5)
    ys[150:] += np.array([4.0, -3.0])  # the regime jumps at step 150
    estimate = InertiaErrorEstimate(n, TC, memory_s=1.0, excitation=1e-3, solve_every=1)
    state = estimate.initial()
    for y, a, k in zip(ys, accs, steps, strict=True):
        estimate.update(state, int(k), y, a)
    np.testing.assert_allclose(estimate.theta(state), delta_m, atol=1e-6)
    no_detector = InertiaErrorEstimate(n, TC, memory_s=1.0, excitation=1e-3, solve_every=1)
    no_detector.JUMP = np.inf
    state = no_detector.initial()
    for y, a, k in zip(ys, accs, steps, strict=True):
        no_detector.update(state, int(k), y, a)
    assert np.abs(no_detector.theta(state) - delta_m).max() > 1e-3  # what the detector prevents (a bias)


def test_inertia_error_estimate_clips_negative_directions_and_ignores_weak_excitation():
    n = 2
    delta_m = np.array([[0.5, 0.0], [0.0, -0.3]])  # an overestimated nominal inertia on joint 2: left uncorrected
    ys, accs, steps = _inertia_stream(200, delta_m, seed=3)
    estimate = InertiaErrorEstimate(n, TC, memory_s=1.0, excitation=1e-3, solve_every=1)
    state = estimate.initial()
    for y, a, k in zip(ys, accs, steps, strict=True):
        estimate.update(state, int(k), y, a)
    np.testing.assert_allclose(estimate.theta(state), [[0.5, 0.0], [0.0, 0.0]], atol=1e-6)
    assert np.linalg.eigvalsh(estimate.theta(state)).min() >= 0.0
    weak = InertiaErrorEstimate(n, TC, memory_s=1.0, excitation=100.0, solve_every=1)  # ridge ≫ the excitation
    state = weak.initial()
    for y, a, k in zip(ys, accs, steps, strict=True):
        weak.update(state, int(k), y, a)
    assert np.abs(weak.theta(state)).max() < 1e-3


def test_the_target_pairs_y_minus_the_inertia_error_and_outputs_it(nominal):
    """With the estimate on, the pair's Y is the plain pair's Y minus ΔM̂ q̈ (ΔM̂ the output after the tick)."""
    draws = _draws(40, seed=4)
    plain = TorqueResidualTarget(*nominal, TorquePairingConfig())
    config = TorquePairingConfig(inertia_memory_s=0.01, inertia_excitation=0.01)
    target = TorqueResidualTarget(*nominal, config)
    assert target.estimates_inertia and not plain.estimates_inertia
    with pytest.raises(RuntimeError, match="inertia_memory_s is 0"):
        plain.get_inertia_correction_output_port()
    context, reference = target.CreateDefaultContext(), plain.CreateDefaultContext()
    simulators = Simulator(target, context), Simulator(plain, reference)
    moved = 0
    for k, d in enumerate(draws):
        for system, c in ((target, context), (plain, reference)):
            system.get_sample_input_port().FixValue(c, d["sample"])
            system.get_sample_valid_input_port().FixValue(c, d["sample_valid"])
            system.get_applied_input_port().FixValue(c, np.concatenate(
                [d["applied_state"], d["applied_acceleration"], d["applied_correction"], d["requested_force"]]))
        for s in simulators:
            s.AdvanceTo((k + 1) * TC)
        pair, base = (s.get_training_pair_output_port().Eval(c) for s, c in ((target, context), (plain, reference)))
        theta = target.get_inertia_correction_output_port().Eval(context).reshape(N, N)
        np.testing.assert_allclose(theta, target.inertia_error(context))
        np.testing.assert_array_equal(pair[:3 * N], base[:3 * N])
        qddot = d["sample"][2 * N:]  # the sample read at t_k is the one fixed at tick k
        np.testing.assert_allclose(pair[3 * N:4 * N], base[3 * N:4 * N] - theta @ qddot, rtol=1e-10, atol=1e-9)
        moved += pair[4 * N] == 2.0
        assert pair[4 * N] in (base[4 * N], 2.0)
    assert np.abs(target.inertia_error(context)).max() > 0.0 and moved >= 1  # random draws excite it


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"inertia_memory_s": -0.1}, "ResidualLearningConfig.inertia_memory_s: expected a finite number >= 0 [s], "
                                     "received -0.1"),
        ({"inertia_memory_s": "2"}, "ResidualLearningConfig.inertia_memory_s: expected a finite number >= 0 [s], "
                                    "received '2'"),
        ({"inertia_excitation": 0.0}, "ResidualLearningConfig.inertia_excitation: expected a finite number > 0 "
                                      "[rad/s²], received 0.0"),
        ({"extrapolation_limit": -1.0}, "ResidualLearningConfig.extrapolation_limit: expected a finite number >= 0 "
                                        "[output scales], received -1.0"),
        ({"extrapolation_limit": float("inf")}, "ResidualLearningConfig.extrapolation_limit: expected a finite "
                                                "number >= 0 [output scales], received inf"),
    ],
)
def test_bad_re_adaptation_fields_raise(kwargs, message):
    with pytest.raises(ValueError, match=re.escape(message)):
        ResidualLearningConfig(**kwargs)


def test_bad_pairing_inertia_fields_and_estimate_arguments_raise():
    with pytest.raises(ValueError, match=re.escape("TorquePairingConfig.inertia_excitation: expected a finite "
                                                   "number > 0 [rad/s²], received -1")):
        TorquePairingConfig(inertia_excitation=-1)
    with pytest.raises(ValueError, match=re.escape("InertiaErrorEstimate.memory_s: expected a finite number > 0 "
                                                   "[s], received 0.0")):
        InertiaErrorEstimate(3, TC, 0.0, 0.01)
    learning = ResidualLearningConfig(inertia_memory_s=0.5, inertia_excitation=0.02)
    pairing = TorquePairingConfig.for_estimator(EstimatorConfig(), TC, learning)
    assert (pairing.inertia_memory_s, pairing.inertia_excitation) == (0.5, 0.02)


def test_the_inertia_estimate_follows_the_sensor_rule_of_the_delay_search():
    # on with the raw central difference (ideal sensing), off with a smoothing window (a stated coarse encoder):
    # its second differences of a smoothed q̈ are the quantisation's, not the inertia's
    learning = ResidualLearningConfig()
    assert learning.inertia_memory_s > 0.0
    raw = TorquePairingConfig.for_estimator(EstimatorConfig(), TC, learning)
    smoothed = TorquePairingConfig.for_estimator(EstimatorConfig(smoothing_window=21, polyorder=3), TC, learning)
    assert raw.inertia_memory_s == learning.inertia_memory_s and raw.max_extra_lag > 0
    assert smoothed.inertia_memory_s == 0.0 and smoothed.max_extra_lag == 0
