"""Wiring stages of :func:`fl_drake.diagrams.build_tracking_diagram` (internal module of :mod:`fl_drake.diagrams`).

The controller, the measurement path (encoder, measurement disturbances, estimator, velocity noise) and the loggers of
the tracking Diagram; see :mod:`fl_drake.diagrams.tracking` for the signal flow and the timing.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import replace

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, DiagramBuilder, OutputPort, System
from pydrake.systems.primitives import MatrixGain, Multiplexer, VectorLogSink

from fl_drake.choices import Controller, ControlMode
from fl_drake.config import Disturbances, SensingConfig
from fl_drake.controller.adaptive_computed_torque import AdaptiveComputedTorqueController
from fl_drake.controller.drake_idc import make_drake_idc
from fl_drake.controller.fl_law import FeedbackLinearizationLaw
from fl_drake.diagrams.disturbances import add_measurement_disturbances, add_velocity_noise
from fl_drake.diagrams.tracking_config import TrackingDiagramConfig
from fl_drake.residual.torque_residual_sampler import TorqueResidualSampler
from fl_drake.world.joint_encoder import JointEncoder

__all__ = ["FL_LAWS", "add_controller", "add_logger", "add_sensing", "after_step_path"]

FL_LAWS = (Controller.NOMINAL, Controller.LEARNED, Controller.ORACLE, Controller.PD)
"""The controllers built as a :class:`~fl_drake.controller.FeedbackLinearizationLaw` (with a correction input)."""


def add_controller(builder: DiagramBuilder, config: TrackingDiagramConfig, nominal: MultibodyPlant,
                   nominal_context: Context) -> System:
    """Add the ``controller`` of ``config.controller`` on the nominal model: an FL law, adaptive or Drake's IDC.

    Parameters
    ----------
    builder : DiagramBuilder
        The tracking Diagram's builder.
    config : TrackingDiagramConfig
        The resolved configuration (controller kind, gains, adaptive gains, period Tc [s]).
    nominal : MultibodyPlant
        The controller's (continuous) model.
    nominal_context : Context
        Its context holding the nominal parameters.
    """
    kind = config.controller
    if kind in FL_LAWS:
        mode = ControlMode.PD if kind == Controller.PD else ControlMode.COMPUTED_TORQUE
        system = FeedbackLinearizationLaw(nominal, nominal_context, config.gains, mode)
    elif kind == Controller.ADAPTIVE:
        system = AdaptiveComputedTorqueController(nominal, nominal_context, config.adaptive_gains,
                                                  period_s=config.period_s)
    else:
        system = make_drake_idc(nominal, nominal_context, config.gains)
    return builder.AddNamedSystem("controller", system)


def after_step_path(config: TrackingDiagramConfig) -> tuple[SensingConfig, Disturbances, bool]:
    """Sensing, disturbances and encoder hold of a measurement path read *after* the plant's step.

    A reader in the discrete phase of ``t_k`` (the :class:`TorqueResidualSampler`) sees the plant's ``q_{k+1}``
    directly, but a sample held before the step (any delay stage) one period late: with a delay of d >= 1 periods
    the path is built with d − 1 (taken off the stated delay first) and an encoder that holds its samples.

    Parameters
    ----------
    config : TrackingDiagramConfig
        The resolved configuration (sensing, disturbances, period Tc [s]).
    """
    tc, sensing, disturbances = config.period_s, config.sensing, config.disturbances
    if sensing.delay_steps(tc) > 0:
        return replace(sensing, delay_s=sensing.delay_s - tc), disturbances, True
    if disturbances.delay_steps(tc) > 0:
        return sensing, replace(disturbances, delay_s=disturbances.delay_s - tc), True
    return sensing, disturbances, False


def add_sensing(builder: DiagramBuilder, config: TrackingDiagramConfig, plant: MultibodyPlant,
                estimator: System) -> tuple[System, System, OutputPort]:
    """Add the measurement path ``plant → encoder → [delay, noise] → estimator → [velocity noise]``.

    Parameters
    ----------
    builder : DiagramBuilder
        The tracking Diagram's builder.
    config : TrackingDiagramConfig
        The resolved configuration (sensing, disturbances, seed, period Tc [s]).
    plant : MultibodyPlant
        The true plant, already in ``builder``.
    estimator : System
        The estimator to add: a :class:`TorqueResidualSampler` (read after the plant's step, named
        ``estimator_and_residual_target``) or a finite-difference estimator (``estimator``).

    Returns
    -------
    tuple
        ``(encoder, estimator, estimate)``: the two named systems and the port of the estimated state (2n).
    """
    n, tc = plant.num_positions(), config.period_s
    sensing, disturbances, hold = config.sensing, config.disturbances, False
    if isinstance(estimator, TorqueResidualSampler):
        sensing, disturbances, hold = after_step_path(config)
    if sensing.is_ideal and sensing.delay_s == 0.0 and not hold:
        encoder = builder.AddNamedSystem("encoder", MatrixGain(np.hstack([np.eye(n), np.zeros((n, n))])))
        builder.Connect(plant.get_state_output_port(), encoder.get_input_port())
        measured = encoder.get_output_port()
    else:
        encoder = builder.AddNamedSystem("encoder", JointEncoder(n, sensing, period_s=tc, seed=config.seed,
                                                                 hold=hold))
        builder.Connect(plant.get_state_output_port(), encoder.get_plant_state_input_port())
        measured = encoder.get_measured_position_output_port()
    measured = add_measurement_disturbances(builder, measured, disturbances, tc)
    name = "estimator_and_residual_target" if isinstance(estimator, TorqueResidualSampler) else "estimator"
    estimator = builder.AddNamedSystem(name, estimator)
    builder.Connect(measured, estimator.get_measured_position_input_port())
    estimate = add_velocity_noise(builder, estimator.get_estimated_state_output_port(), config.disturbances, tc)
    return encoder, estimator, estimate


def add_logger(builder: DiagramBuilder, name: str, signals: Mapping, period: float
               ) -> tuple[VectorLogSink, dict[str, slice]]:
    """One ``VectorLogSink`` of the multiplexed ``signals`` (name → output port) and the rows of each.

    Parameters
    ----------
    builder : DiagramBuilder
        The tracking Diagram's builder.
    name : str
        Name of the logger (its multiplexer is ``{name}_stack``).
    signals : Mapping
        Signal name → output port, in row order.
    period : float
        Publish period of the logger [s].
    """
    sizes = [port.size() for port in signals.values()]
    stack = builder.AddNamedSystem(f"{name}_stack", Multiplexer(sizes))
    layout, start = {}, 0
    for i, (signal, port) in enumerate(signals.items()):
        builder.Connect(port, stack.get_input_port(i))
        layout[signal] = slice(start, start + sizes[i])
        start += sizes[i]
    sink = builder.AddNamedSystem(name, VectorLogSink(start, period))
    builder.Connect(stack.get_output_port(0), sink.get_input_port())
    return sink, layout
