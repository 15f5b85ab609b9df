"""The iiwa over LCM (issue 16 item 2): the plant-free controller against Drake's own simulated torque-only driver.

Everything goes through ``IIWA_STATUS`` / ``IIWA_COMMAND`` on ``DrakeLcm("memq://")``; the robot is Drake's
``BuildIiwaControl`` unchanged on the true iiwa. Measured here (drake 1.51.1): the driver publishes every 5 ms, the
bus adds one period of round-trip delay (measurement 0, actuation 1), and over 10 s with ideal sensing, mismatch 0.2,
seed 0, the learned controller's RMS error is 0.89–1.03× the oracle's and 4.7–8.0× below the nominal's on the
moving joints (nominal/oracle, the ceiling, is 4.7 on joint 6). With a 20-bit encoder and the iiwa friction preset
on the simulated robot (``IiwaTrackingConfig(sensing=SensingConfig(encoder_bits=20), friction=True)``) the status
positions are multiples of ``2π/2**20`` rad within half a count of the true ones, and learning still beats the
nominal controller, by far less: 1.5–2.9× over 10 s, seeds 0–2 (``benchmarks/bench_iiwa_lcm.py``).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from pydrake.lcm import DrakeLcm
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import DiagramBuilder
from pydrake.systems.lcm import LcmInterfaceSystem

from fl_drake.config import SensingConfig
from fl_drake.config.disturbances import Disturbances
from fl_drake.config.payload import Payload
from fl_drake.experiments import IiwaTrackingConfig
from fl_drake.interfaces import (
    SIMULATED_STATUS_PERIOD_S,
    IiwaLcmConfig,
    SimulatedIiwaSession,
    StatusError,
    build_iiwa_lcm_controller,
    measure_bus_delay,
    nan_status,
    run_iiwa_lcm,
    simulated_robot_config,
)

MOVING = slice(0, 6)  # joint 7's amplitude is 0 in the iiwa task
DURATION_S = 10.0


def _config(controller: str, **overrides) -> IiwaLcmConfig:
    return simulated_robot_config(IiwaTrackingConfig(controller=controller), **overrides)


@pytest.fixture(scope="module")
def runs():
    return {kind: run_iiwa_lcm(_config(kind), DURATION_S) for kind in ("nominal", "learned", "oracle")}


def test_the_bus_adds_one_period_of_round_trip_delay(runs):
    delay = measure_bus_delay(runs["oracle"])
    assert delay["measurement_periods"] == 0 and delay["measurement_error"] == 0.0
    assert delay["actuation_periods"] == 1
    residuals = delay["actuation_residuals"]
    assert residuals[1] < 1e-9 < 1e-3 < min(residuals[0], residuals[2])


def test_learned_beats_nominal_and_stays_near_the_oracle_through_lcm(runs):
    nominal, learned, oracle = (runs[k].rms_error[MOVING] for k in ("nominal", "learned", "oracle"))
    print("nominal/learned", np.round(nominal / learned, 2), "learned/oracle", np.round(learned / oracle, 2))
    assert runs["learned"].num_gp_points > 0
    assert np.all(nominal / learned >= 4.0)       # issue target 5; nominal/oracle (the ceiling) is 4.7 on joint 6
    assert np.median(nominal / learned) >= 5.0
    assert np.all(learned / oracle <= 1.2)        # issue target 1.5, goal 1.2
    assert np.all(nominal / oracle >= 4.0)


def test_the_delay_search_finds_the_unstated_bus_delay_and_without_it_learning_is_spoilt():
    """The bus's one-period round trip left unstated: the pairing's delay search finds it (the run is within 1 % of
    the one with the delay stated); with the search off the wrong pairs spoil learning (> 3× the error)."""
    tracking = IiwaTrackingConfig(controller="learned")
    config = simulated_robot_config(tracking)
    unstated = replace(config, tracking=replace(config.tracking, sensing=replace(config.tracking.sensing,
                                                                                 delay_s=0.0)))
    blind = replace(unstated, tracking=replace(unstated.tracking, learning=replace(
        unstated.tracking.learning, max_unannounced_delay_s=0.0)))
    stated, found, wrong = run_iiwa_lcm(config, 2.0), run_iiwa_lcm(unstated, 2.0), run_iiwa_lcm(blind, 2.0)
    np.testing.assert_allclose(found.rms_error[MOVING], stated.rms_error[MOVING], rtol=1e-2)  # measured: 6e-4
    assert np.all(wrong.rms_error[MOVING] > 3.0 * stated.rms_error[MOVING])


def _encoder_friction(controller: str, seed: int = 0) -> IiwaLcmConfig:
    return simulated_robot_config(IiwaTrackingConfig(controller=controller, seed=seed,
                                                     sensing=SensingConfig(encoder_bits=20), friction=True))


def test_a_20_bit_encoder_and_friction_through_lcm_quantise_the_status_and_learning_still_helps():
    """2 s, seed 0. Measured (drake 1.51.1): nominal/learned 2.39 1.89 2.16 2.62 12.7 10.0 on joints 1–6 (seeds 1
    and 2: min 3.71 and 2.09; with the learner's trust region centred on the noisy newest target and not widened by
    the targets' noise, 0.13–0.42: ``TARGET_NOISE_WIDENING``); the friction raises the oracle's error 20–180× over
    the ideal robot's (the oracle does not know it); received positions are 3e-11 counts off the grid at most."""
    runs = {kind: run_iiwa_lcm(_encoder_friction(kind), 2.0) for kind in ("nominal", "learned", "oracle")}
    step = 2.0 * np.pi / 2**20
    for run in runs.values():
        counts = run.measured / step
        np.testing.assert_allclose(counts, np.round(counts), rtol=0.0, atol=1e-6)  # measured: 3e-11 counts
        assert np.abs(run.measured - run.q).max() <= 0.5 * step * (1 + 1e-9)  # the same tick, half a count
        assert np.abs(run.measured - run.q).max() > 0.4 * step
    assert measure_bus_delay(runs["oracle"])["measurement_periods"] == 0
    nominal, learned = runs["nominal"].rms_error[MOVING], runs["learned"].rms_error[MOVING]
    print("nominal/learned", np.round(nominal / learned, 2))
    assert runs["learned"].num_gp_points > 0
    assert np.all(nominal / learned >= 1.3)
    ideal_oracle = run_iiwa_lcm(_config("oracle"), 2.0).rms_error[MOVING]
    assert np.all(runs["oracle"].rms_error[MOVING] > 10.0 * ideal_oracle)


def test_the_world_is_built_from_the_tracking_config_and_what_it_cannot_apply_is_refused():
    session = SimulatedIiwaSession(_encoder_friction("nominal"))
    assert session.world.encoder.config.encoder_bits == 20 and session.world.encoder.delay_steps == 0
    assert session.world.friction.params.viscous[0] == pytest.approx(0.2415)
    ideal = SimulatedIiwaSession(_config("nominal"))
    assert ideal.world.encoder is None and ideal.world.friction is None
    noisy = SimulatedIiwaSession(simulated_robot_config(IiwaTrackingConfig(
        controller="nominal", seed=3, sensing=SensingConfig(noise_std=1e-4))))
    noisy.advance_to(0.05)
    run = noisy.result()
    assert 2e-5 < np.std(run.measured - run.q) < 5e-4
    tracking = IiwaTrackingConfig(controller="nominal")
    with pytest.raises(ValueError, match=r"simulated_robot_config\.tracking\.sensing\.delay_s: expected 0 s"):
        simulated_robot_config(replace(tracking, sensing=SensingConfig(delay_s=0.005)))
    refused = {"disturbances": Disturbances(damping=0.1), "payload": Payload(mass_kg=1.0),
               "plant_time_step_s": 0.001}
    for name, value in refused.items():
        with pytest.raises(ValueError, match=rf"SimulatedIiwaSession\.config\.tracking\.{name}: expected"):
            SimulatedIiwaSession(simulated_robot_config(replace(tracking, **{name: value})))


def test_the_command_leaves_out_the_nominal_gravity():
    session = SimulatedIiwaSession(_config("nominal"))
    session.advance_to(0.05)
    logs = session.controller.logs(session.controller_context)
    difference = logs["torque"] - logs["command"]  # ĝ(q̂): holds the arm (joint 2 carries most of it)
    assert np.abs(difference[:, 1]).min() > 10.0
    plain = SimulatedIiwaSession(_config("nominal", cabinet_gravity_compensation=False))
    plain.advance_to(0.01)
    logs = plain.controller.logs(plain.controller_context)
    np.testing.assert_array_equal(logs["torque"], logs["command"])


def test_a_stale_status_stops_the_run():
    session = SimulatedIiwaSession(_config("nominal"))
    session.advance_to(0.1)
    periods = round(0.05 / SIMULATED_STATUS_PERIOD_S)
    for _ in range(periods):  # 50 ms old at most: still accepted
        session.step(robot_silent=True)
    with pytest.raises(StatusError, match=r"expected a status at most 0\.05 s old .* received one 0\.055000 s old"):
        session.step(robot_silent=True)


def test_a_non_finite_status_stops_the_run_and_nothing_is_learned_from_it():
    faulty, clean = SimulatedIiwaSession(_config("learned")), SimulatedIiwaSession(_config("learned"))
    faulty.advance_to(0.5)
    clean.advance_to(0.5)
    q = faulty.result().q[-1].copy()
    q[3] = np.nan
    utime = round((faulty.time + SIMULATED_STATUS_PERIOD_S) * 1e6)
    with pytest.raises(StatusError, match=r"expected a finite lcmt_iiwa_status .* nan"):
        faulty.step(publish_after_status=nan_status(utime, q))
    clean.step()
    gp_faulty = faulty.controller.controller.gp(faulty.controller_context)
    gp_clean = clean.controller.controller.gp(clean.controller_context)
    assert gp_faulty.n_samples == gp_clean.n_samples > 0
    assert np.isfinite(gp_faulty.X).all() and np.isfinite(gp_faulty.Y).all()
    np.testing.assert_array_equal(gp_faulty.X, gp_clean.X)


def test_a_status_from_the_future_is_refused():
    session = SimulatedIiwaSession(_config("nominal"))
    session.advance_to(0.02)
    q = session.result().q[-1]
    with pytest.raises(StatusError, match=r"expected a status at or before t = 0\.025000 s, received one from"):
        session.step(publish_after_status=nan_status(round(0.5e6), q))


def test_no_status_at_all_is_refused():
    lcm = DrakeLcm("memq://")
    builder = DiagramBuilder()
    builder.AddSystem(LcmInterfaceSystem(lcm))
    builder.AddSystem(build_iiwa_lcm_controller(_config("nominal"), lcm))
    simulator = Simulator(builder.Build())
    with pytest.raises(StatusError, match=r"expected an lcmt_iiwa_status by t = 0\.000000 s, received none"):
        simulator.Initialize()


def test_config_is_validated():
    tracking = IiwaTrackingConfig(controller="nominal")
    with pytest.raises(ValueError, match=r"IiwaLcmConfig\.tracking\.period_s: expected the status period 0\.005 s"):
        IiwaLcmConfig(tracking, status_period_s=0.005)
    with pytest.raises(ValueError, match=r"IiwaLcmConfig\.max_status_age_s: expected a finite number > 0"):
        IiwaLcmConfig(tracking, max_status_age_s=0.0)
    with pytest.raises(ValueError, match=r"IiwaLcmConfig\.cabinet_gravity_compensation: expected a bool"):
        IiwaLcmConfig(tracking, cabinet_gravity_compensation="yes")
    with pytest.raises(ValueError, match=r"IiwaLcmConfig\.command_channel: expected a channel other than"):
        IiwaLcmConfig(tracking, command_channel="IIWA_STATUS")
    with pytest.raises(ValueError, match=r"SimulatedIiwaSession\.config\.status_period_s"):
        SimulatedIiwaSession(IiwaLcmConfig(tracking))
