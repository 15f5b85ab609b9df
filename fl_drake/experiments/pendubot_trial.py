"""Simulate one Pendubot swing-up trial of a :class:`~fl_drake.diagrams.SwingUpTrialConfig` and return its logs."""

from __future__ import annotations

import numpy as np
from pydrake.systems.analysis import Simulator
from pydrake.systems.framework import EventStatus

from fl_drake import _validation as v
from fl_drake._blas import single_threaded_blas
from fl_drake.diagrams.swingup import SwingUpTrialConfig, build_swingup_diagram
from fl_drake.experiments.pendubot_results import TrialRecord
from fl_drake.learning import OnlineGaussianProcess

__all__ = ["DIVERGENCE_SPEED", "run_swingup_trial"]

DIVERGENCE_SPEED = 60.0
"""A trial stops when a joint speed of the true plant reaches this [rad/s] (it has diverged)."""


def run_swingup_trial(config: SwingUpTrialConfig, duration_s: float
                      ) -> tuple[TrialRecord, OnlineGaussianProcess | None]:
    """Build and simulate one trial from rest at q = 0 for ``duration_s`` (or until it diverges).

    Parameters
    ----------
    config : SwingUpTrialConfig
        The trial.
    duration_s : float
        Simulated time [s], > 0.

    Returns
    -------
    tuple[TrialRecord, OnlineGaussianProcess or None]
        The logs at the control period (t = 0 … duration_s) and a copy of the ε_a GP the trial ended with (None
        without ε_a).
    """
    duration = v.positive("run_swingup_trial", "duration_s", duration_s, unit="s")
    trial = build_swingup_diagram(config)
    simulator = Simulator(trial.diagram)
    plant_context = trial.plant.GetMyContextFromRoot(simulator.get_context())
    state_port = trial.plant.get_state_output_port()

    def monitor(root_context):
        if not np.all(np.abs(state_port.Eval(plant_context)[2:]) < DIVERGENCE_SPEED):
            return EventStatus.ReachedTermination(trial.diagram, f"trial diverged (|qdot| >= {DIVERGENCE_SPEED} rad/s)")
        return EventStatus.DidNothing()

    simulator.set_monitor(monitor)
    simulator.Initialize()
    with single_threaded_blas():  # one BLAS thread for the loop's small GP matrices (fl_drake._blas)
        simulator.AdvanceTo(duration)
    context = simulator.get_context()
    logs = {name: sink.FindLog(context) for name, sink in trial.loggers.items()}
    learned = None
    if trial.learner is not None:
        learned = trial.learner.gp_in(trial.learner.GetMyContextFromRoot(context)).copy()
    data = {name: log.data().T for name, log in logs.items()}
    record = TrialRecord(times=logs["state"].sample_times().copy(), states=data["state"][:, :4].copy(),
                         measured=data["measured"].copy(), torque=data["torque"][:, 0].copy(),
                         residual=data["residual"][:, 0].copy(), reference=data["reference"].copy(),
                         saturated=data["saturated"][:, 0].copy())
    return record, learned
