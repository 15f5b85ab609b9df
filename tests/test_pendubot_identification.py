"""Base-parameter refit of the Pendubot: the regressor against Drake's inverse dynamics, recovery, physical models."""

from __future__ import annotations

import numpy as np
import pytest
from pydrake.multibody.tree import MultibodyForces

from fl_drake.diagrams.swingup import nominal_pendubot_plant
from fl_drake.experiments.pendubot_identification import (
    base_parameters,
    parameters_from_base,
    pendubot_regressor,
    refit_parameters,
)
from fl_drake.models import PendubotParameters
from fl_drake.planning.residual_dynamics import PendubotDynamics
from fl_drake.residual.finite_difference import savgol_derivatives

ROBOTS = [PendubotParameters(b1=0.01, b2=0.02), PendubotParameters.dfki_c0()]


def _inverse_dynamics(params: PendubotParameters, q, qd, qdd) -> np.ndarray:
    """M(q) q̈ + n(q, q̇) of Drake's plant of ``params`` (gravity and damping included)."""
    plant, context = nominal_pendubot_plant(params)
    plant.SetPositionsAndVelocities(context, np.r_[q, qd])
    forces = MultibodyForces(plant)
    plant.CalcForceElementsContribution(context, forces)
    return plant.CalcInverseDynamics(context, qdd, forces)


@pytest.mark.parametrize("params", ROBOTS, ids=["default", "dfki_c0"])
def test_regressor_times_base_parameters_is_drakes_inverse_dynamics(params):
    rng = np.random.default_rng(1)
    q, qd, qdd = rng.uniform(-3, 3, (6, 2)), rng.uniform(-8, 8, (6, 2)), rng.uniform(-50, 50, (6, 2))
    rows = pendubot_regressor(q, qd, qdd, params.l1, params.gravity) @ base_parameters(params)
    expected = np.array([_inverse_dynamics(params, *z) for z in zip(q, qd, qdd, strict=True)])
    assert np.allclose(rows[:6], expected[:, 0], rtol=1e-10, atol=1e-12)
    assert np.allclose(rows[6:], expected[:, 1], rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("params", ROBOTS, ids=["default", "dfki_c0"])
def test_parameters_from_base_keep_the_planar_dynamics(params):
    template = PendubotParameters(m1=0.3, m2=0.2, l1=params.l1, l2=params.l2, torque_limit=params.torque_limit)
    rebuilt = parameters_from_base(base_parameters(params), template)
    assert np.allclose(base_parameters(rebuilt), base_parameters(params), rtol=1e-12)
    rng = np.random.default_rng(2)
    for q, qd, qdd in zip(rng.uniform(-3, 3, (3, 2)), rng.uniform(-5, 5, (3, 2)), rng.uniform(-9, 9, (3, 2)),
                          strict=True):
        assert np.allclose(_inverse_dynamics(rebuilt, q, qd, qdd), _inverse_dynamics(params, q, qd, qdd), rtol=1e-9)
    assert parameters_from_base(np.array([0.05, -0.01, 0.1, 0.2, 0, 0]), template) is None  # J2 < 0: no robot


def _trajectory(params: PendubotParameters, steps: int = 3000, period: float = 1e-3):
    """Positions and torques of Drake's discrete-plant integrator (semi-implicit Euler) under a chirp torque.

    Amplitude: half the torque that holds link 1 horizontal (a swinging, not spinning, robot).
    """
    dyn = PendubotDynamics(params)
    amplitude = 0.5 * base_parameters(params)[3] * params.gravity
    x = np.zeros(4)
    q, torque = [], []
    for k in range(steps):
        tau = amplitude * np.sin(2.0 * np.pi * (0.3 + 0.4 * k * period) * k * period)
        q.append(x[:2].copy())
        torque.append(tau)
        v = x[2:] + period * dyn.state_derivative(x, tau)[2:]
        x = np.r_[x[:2] + period * v, v]
    return np.array(q), np.array(torque)


@pytest.mark.parametrize("params", ROBOTS, ids=["default", "dfki_c0"])
def test_refit_recovers_the_true_base_parameters_from_positions_and_torque(params):
    q_meas, torque = _trajectory(params)
    q, qd, qdd = savgol_derivatives(q_meas, 1e-3, 31, 3)
    inner = slice(20, -20)
    wrong = PendubotParameters(m1=1.3 * params.m1, m2=0.7 * params.m2, l1=params.l1, l2=params.l2,
                               lc1=0.7 * params.lc1, lc2=1.3 * params.lc2, I1=1.3 * params.I1, I2=0.7 * params.I2,
                               torque_limit=params.torque_limit)
    refit = refit_parameters(q[inner], qd[inner], qdd[inner], torque[inner], wrong)
    truth, before = base_parameters(params), base_parameters(wrong)
    assert np.max(np.abs(before[:4] - truth[:4]) / truth[:4]) > 0.2
    assert np.allclose(base_parameters(refit)[:4], truth[:4], rtol=0.01)
    assert refit_parameters(q[:10], qd[:10], qdd[:10], torque[:10], wrong) is None  # too few samples
