"""World stages of :func:`fl_drake.diagrams.build_tracking_diagram` (internal module of :mod:`fl_drake.diagrams`).

The measurement path (encoder, measurement disturbances), the velocity perturbation a robustness test feeds to the
controller, and the loggers; see :mod:`fl_drake.diagrams.tracking` for the composition and the timing.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder, OutputPort, System
from pydrake.systems.primitives import MatrixGain, Multiplexer, VectorLogSink

from fl_drake.config import Disturbances
from fl_drake.diagrams.disturbances import VELOCITY_NOISE_STREAM, add_measurement_disturbances
from fl_drake.diagrams.tracking_config import TrackingDiagramConfig
from fl_drake.world.joint_encoder import JointEncoder
from fl_drake.world.noise_source import GaussianNoiseSource

__all__ = ["add_logger", "add_sensing", "velocity_perturbation"]


def add_sensing(builder: DiagramBuilder, config: TrackingDiagramConfig, plant: MultibodyPlant
                ) -> tuple[System, OutputPort]:
    """Add the measurement path ``plant → encoder → [delay, position noise]`` of the world.

    Parameters
    ----------
    builder : DiagramBuilder
        The tracking Diagram's builder.
    config : TrackingDiagramConfig
        The resolved configuration (sensing, disturbances, seed, period Tc [s]).
    plant : MultibodyPlant
        The true plant, already in ``builder``.

    Returns
    -------
    tuple
        ``(encoder, measured_position)``: the named encoder and the port the controller reads (n) [rad].
    """
    n, tc, sensing = plant.num_positions(), config.period_s, config.sensing
    if sensing.is_ideal and sensing.delay_s == 0.0:
        encoder = builder.AddNamedSystem("encoder", MatrixGain(np.hstack([np.eye(n), np.zeros((n, n))])))
        builder.Connect(plant.get_state_output_port(), encoder.get_input_port())
        measured = encoder.get_output_port()
    else:
        encoder = builder.AddNamedSystem("encoder", JointEncoder(n, sensing, period_s=tc, seed=config.seed))
        builder.Connect(plant.get_state_output_port(), encoder.get_plant_state_input_port())
        measured = encoder.get_measured_position_output_port()
    return encoder, add_measurement_disturbances(builder, measured, config.disturbances, tc)


def velocity_perturbation(builder: DiagramBuilder, disturbances: Disturbances, n: int, period_s: float
                          ) -> OutputPort:
    """The ``velocity_noise`` source ``(0, σ_v ⊙ z_k)`` (2n) for the controller's ``estimate_perturbation``.

    Parameters
    ----------
    builder : DiagramBuilder
        The tracking Diagram's builder.
    disturbances : Disturbances
        ``velocity_noise_std`` (n) [rad/s] and ``seed`` (stream 2, as :func:`~fl_drake.diagrams.add_velocity_noise`).
    n : int
        Number of joints.
    period_s : float
        Control period Tc [s].
    """
    std = np.concatenate([np.zeros(n), disturbances.per_joint("velocity_noise_std", n)])
    source = builder.AddNamedSystem("velocity_noise", GaussianNoiseSource(tuple(std), period_s, disturbances.seed,
                                                                         VELOCITY_NOISE_STREAM))
    return source.get_noise_output_port()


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
