"""A payload attached to the true iiwa mid-run: its mass matrix, when it acts, the oracle's knowledge, metrics."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import JacobianWrtVariable

from fl_drake.config.payload import Payload
from fl_drake.config.trajectory import SinusoidalTrajectoryConfig
from fl_drake.diagrams.tracking import TrackingDiagramConfig, build_tracking_diagram
from fl_drake.experiments.iiwa_payload import run_iiwa_payload
from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig, run_iiwa_tracking
from fl_drake.models import add_iiwa7

TC = 1e-3
# A faster task (2-s period, no torque saturation) so that a period before and after the change fits a short run.
FAST = replace(SinusoidalTrajectoryConfig.iiwa_default(), base_period_s=2.0)


def _plant() -> MultibodyPlant:
    plant = MultibodyPlant(0.0)
    add_iiwa7(plant)
    plant.Finalize()
    return plant


@pytest.mark.parametrize("inertia", [None, (0.02, 0.025, 0.015, 0.001, -0.002, 0.0015)])
def test_the_payload_adds_its_spatial_inertia_mapped_through_the_flange_jacobians(inertia):
    """ΔM(q) = m J_vPᵀ J_vP + J_ωᵀ R I Rᵀ J_ω: P the payload's COM on the flange, R the flange's orientation.

    The rigid-body formula for one more body fixed to the flange, independent of how Drake stores inertia.
    """
    payload = Payload(mass_kg=2.0, com_m=(0.01, -0.02, 0.05), inertia=inertia)
    plant = _plant()
    before, after = plant.CreateDefaultContext(), plant.CreateDefaultContext()
    payload.attach(plant, after)
    flange = plant.GetFrameByName("iiwa_link_ee")
    rng = np.random.default_rng(1)
    for _ in range(3):
        q = rng.uniform(-1.5, 1.5, 7)
        for context in (before, after):
            plant.SetPositions(context, q)
        Jv = plant.CalcJacobianTranslationalVelocity(before, JacobianWrtVariable.kV, flange, np.asarray(payload.com_m),
                                                     plant.world_frame(), plant.world_frame())
        Jw = plant.CalcJacobianSpatialVelocity(before, JacobianWrtVariable.kV, flange, np.zeros(3),
                                               plant.world_frame(), plant.world_frame())[:3]
        R = flange.CalcPoseInWorld(before).rotation().matrix()
        expected = payload.mass_kg * Jv.T @ Jv + Jw.T @ R @ payload.inertia_matrix() @ R.T @ Jw
        np.testing.assert_allclose(plant.CalcMassMatrix(after) - plant.CalcMassMatrix(before), expected,
                                   rtol=1e-10, atol=1e-12)


def _residual(plant, context, q_prev, q, q_next, tau):
    """M(q) a + C(q, v) v − g(q) − τ for the step from q with v = (q − q_prev)/Tc, a = second difference."""
    v, a = (q - q_prev) / TC, (q_next - 2.0 * q + q_prev) / TC**2
    plant.SetPositionsAndVelocities(context, np.concatenate((q, v)))
    return (plant.CalcMassMatrix(context) @ a + plant.CalcBiasTerm(context)
            - plant.CalcGravityGeneralizedForces(context) - tau)


def test_the_true_plant_carries_the_payload_from_its_attach_time_and_not_before():
    """From the logged positions and torques: each step's acceleration obeys the dynamics without the payload
    before t_a = 0.05 s and with it from t_a on (exactly, at 1e-6 N·m), and never the other one."""
    attach = 0.05
    payload = Payload(attach_at_s=attach)
    result = run_iiwa_tracking(IiwaTrackingConfig(controller="nominal", duration_s=0.1, payload=payload))
    plant = _plant()
    without, with_payload = plant.CreateDefaultContext(), plant.CreateDefaultContext()
    payload.attach(plant, with_payload)
    k_attach = round(attach / TC)
    for j in range(1, result.t.size - 1):
        args = (result.q[j - 1], result.q[j], result.q[j + 1], result.tau[j])
        right, wrong = (with_payload, without) if j >= k_attach else (without, with_payload)
        assert np.abs(_residual(plant, right, *args)).max() < 1e-6, j
        assert np.abs(_residual(plant, wrong, *args)).max() > 1e-2, j


def test_the_oracle_learns_of_the_payload_at_its_attach_time():
    """The oracle's correction is 0 before t_a and the payload's inverse dynamics from t_a on; with it the oracle
    keeps tracking to its floor after the change."""
    config = IiwaTrackingConfig(controller="oracle", trajectory=FAST, duration_s=3.0, payload=Payload(attach_at_s=1.5))
    result = run_iiwa_tracking(config)
    before = result.t < 1.5 - 1e-9
    assert not result.eps[before].any() and np.abs(result.eps[~before]).max() > 0.5
    assert result.saturation_fraction == 0.0
    assert result.rms_error_over(2.0).max() < 2.0 * result.rms_error_over(0.5, 1.5).max()
    tracking = build_tracking_diagram(TrackingDiagramConfig(controller="oracle", payload=Payload()))
    assert "payload_knowledge" in {s.get_name() for s in tracking.controller.diagram.GetSystems()}


@pytest.mark.slow
def test_payload_metrics_of_every_controller():
    """Metrics from their definitions; the oracle, told of the payload, never leaves its band (recovery 0 s)."""
    comparison = run_iiwa_payload(IiwaTrackingConfig(trajectory=FAST, duration_s=6.0),
                                  Payload(attach_at_s=2.0), controllers=("nominal", "oracle"))
    for label, result in comparison.results.items():
        p = result.payload
        assert p is not None and p.attach_at_s == 2.0 and result.recovery_time_s == p.recovery_time_s
        assert p.peak_after >= p.pre_change_rms > 0.0
        norm = np.linalg.norm(result.error, axis=1)
        window = (result.t >= 0.0 - 1e-9) & (result.t < 2.0 - 1e-9)
        assert p.pre_change_rms == pytest.approx(np.sqrt(np.mean(norm[window] ** 2)), rel=1e-12), label
        assert p.post_change_rms == pytest.approx(np.sqrt(np.mean(norm[result.t >= 4.0 - 1e-9] ** 2)), rel=1e-12)
    assert comparison.results["oracle"].recovery_time_s == 0.0
    assert comparison.results["oracle"].metrics()["payload"]["recovery_time_s"] == 0.0
    assert comparison.results["nominal"].payload.post_over_pre > 1.5  # the unknown payload worsens nominal FL


def test_bad_payloads_raise():
    for kwargs, match in (({"mass_kg": 0.0}, "Payload.mass_kg"), ({"com_m": (0.0, 0.1)}, "Payload.com_m"),
                          ({"inertia": (1.0, 1.0, 5.0, 0.0, 0.0, 0.0)}, "Payload.inertia"),
                          ({"attach_at_s": -1.0}, "Payload.attach_at_s"), ({"frame": ""}, "Payload.frame")):
        with pytest.raises(ValueError, match=match):
            Payload(**kwargs)
    with pytest.raises(ValueError, match="Payload.frame"):
        build_tracking_diagram(TrackingDiagramConfig(payload=Payload(frame="gripper")))
    with pytest.raises(ValueError, match="IiwaTrackingConfig.payload"):
        IiwaTrackingConfig(duration_s=5.0, payload=Payload(attach_at_s=10.0))
    with pytest.raises(ValueError, match="run_iiwa_payload.payload"):
        run_iiwa_payload(IiwaTrackingConfig(duration_s=12.0), Payload(attach_at_s=10.0))


def test_the_learned_controller_re_adapts_after_a_payload_off_the_flange_axis():
    """2 kg 8 cm off the flange axis (the wrist's inertia × 22) at 4 s of a 2-s-period task: with the inertia-error
    estimate and the trust region (the defaults) the learned controller recovers within 1 s and ends within 2× its
    pre-change error; without them (the pairing and learner of before) it never recovers (measured: final / before
    310, the arm breaks away). Issue 17, item 3."""
    from fl_drake.config.learning import ResidualLearningConfig

    payload = Payload(mass_kg=2.0, com_m=(0.08, 0.0, 0.02), attach_at_s=4.0)
    config = IiwaTrackingConfig(trajectory=FAST, duration_s=8.0)
    adapted = run_iiwa_payload(config, payload, controllers=("learned",)).results["learned"].payload
    assert adapted.recovery_time_s is not None and adapted.recovery_time_s <= 1.0
    assert adapted.post_over_pre <= 2.0
    plain = replace(config, learning=ResidualLearningConfig(inertia_memory_s=0.0, extrapolation_limit=0.0))
    before = run_iiwa_payload(plain, payload, controllers=("learned",)).results["learned"].payload
    assert before.recovery_time_s is None and before.post_over_pre > 10.0


def test_payload_grid_table_rows_from_a_bench_report():
    from fl_drake.reporting.iiwa import payload_grid_table

    metrics = {"recovery_time_s": 0.25, "post_over_pre": 1.2, "peak_after": 0.01}
    report = {"runs": [{"place": "axial", "mass_kg": 2.0, "seed": 0, "controllers": {"learned": metrics}},
                       {"place": "offset", "mass_kg": 4.0, "seed": 1, "controllers": {"nominal": metrics}}]}
    table = payload_grid_table(report).splitlines()
    assert table[0].startswith("| place | mass [kg] | seed | recovery [s] | final / before |")
    assert len(table) == 3 and table[2].startswith("| axial | 2 | 0 | 0.25 | 1.2 |")
