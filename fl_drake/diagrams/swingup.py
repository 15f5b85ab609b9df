"""One Pendubot swing-up trial: true discrete plant, encoder, estimator, collocated PFL + plan stabilizer, online ε_a.

Signal flow (one control period Tc; every block is a direct-feedthrough function of its input plus its own
memory, so the torque at t_k uses q_k)::

    plant ─state─▶ JointEncoder ─q─▶ FiniteDifferenceEstimator ─(q, q̇)_k─▶ TrajectoryStabilizer ─u_k─▶ PFL ─τ_k─▶ plant
                                         │ sample (q, q̇, q̈)_{k-lag}          (q, q̇, u)_k ─▶ learner query    ▲ ε_a
                                         ▼                                                                 │
                               ActuatedResidualTarget ◀─ τ_k, u_k (stored at t_k) ─▶ GaussianProcessResidualLearner

The learner's update at t_k adds the pair of step k − lag and predicts ε_a at (q_k, q̇_k, u_k); that prediction is
held and acts from step k + 1 on. The target pairs each sample with the actuation that acted over its step, so the
one-step hold does not corrupt the pairs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import AddMultibodyPlantSceneGraph, MultibodyPlant
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, LogVectorOutput, Multiplexer, VectorLogSink

from fl_drake.learning.gaussian_process import OnlineGaussianProcess
from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.systems.actuated_residual_target import ActuatedResidualTarget, ActuatedResidualTargetConfig
from fl_drake.systems.finite_difference import FiniteDifferenceConfig, FiniteDifferenceEstimator
from fl_drake.systems.gp_residual_learner import GaussianProcessResidualLearner, ResidualLearnerConfig
from fl_drake.systems.joint_encoder import EncoderConfig, JointEncoder
from fl_drake.systems.partial_feedback_linearization import CollocatedPFLController
from fl_drake.systems.trajectory_stabilizer import TrajectoryStabilizer

__all__ = ["SwingUpDiagram", "build_swingup_diagram"]


@dataclass(frozen=True)
class SwingUpDiagram:
    """The built trial and handles to its parts.

    Attributes
    ----------
    diagram : Diagram
        The whole trial.
    plant : MultibodyPlant
        The true (simulated) discrete plant.
    controller : CollocatedPFLController
        The PFL.
    stabilizer : TrajectoryStabilizer
        The outer loop.
    learner : GaussianProcessResidualLearner or None
        ε_a learner (None when ε_a is disabled).
    state_log, measured_log, actuation_log, residual_log, command_log, reference_log, saturated_log : VectorLogSink
        Loggers at Tc of the true plant state (2n), measured positions (n), saturated actuation (m),
        ε_a (m), u (m), the stabilizer's reference (2n) and the saturation flag (1).
    """

    diagram: Diagram
    plant: MultibodyPlant
    controller: CollocatedPFLController
    stabilizer: TrajectoryStabilizer
    learner: GaussianProcessResidualLearner | None
    state_log: VectorLogSink
    measured_log: VectorLogSink
    actuation_log: VectorLogSink
    residual_log: VectorLogSink
    command_log: VectorLogSink
    reference_log: VectorLogSink
    saturated_log: VectorLogSink


def build_swingup_diagram(
    true_parameters: PendubotParameters,
    nominal_plant: MultibodyPlant,
    nominal_context: Context,
    stabilizer: TrajectoryStabilizer,
    residual_gp: OnlineGaussianProcess | None,
    period_s: float = 1e-3,
    encoder: EncoderConfig | None = None,
    estimator: FiniteDifferenceConfig | None = None,
    learn_residual: bool = True,
    acceleration_input: str = "measured",
) -> SwingUpDiagram:
    """Build one swing-up trial.

    Parameters
    ----------
    true_parameters : PendubotParameters
        Parameters of the simulated (true) Pendubot.
    nominal_plant : MultibodyPlant
        The controller's finalized nominal Pendubot plant (not added to the diagram).
    nominal_context : Context
        Its context holding the nominal (perturbed) parameters.
    stabilizer : TrajectoryStabilizer
        Outer loop (plan + gains); a fresh instance per diagram.
    residual_gp : OnlineGaussianProcess or None
        Initial ε_a GP (input (q, q̇, q̈_a) of size 2n + m, output m); None = no ε_a (zero residual).
    period_s : float
        Control and plant period Tc [s] (> 0).
    encoder : EncoderConfig, optional
        Default: ideal encoder at ``period_s``.
    estimator : FiniteDifferenceConfig, optional
        Default: central differences at ``period_s``.
    learn_residual : bool
        Whether the ε_a learner adds samples (False = prediction from ``residual_gp`` only).
    acceleration_input : {"measured", "commanded"}
        Last block of the ε_a training input (see :class:`ActuatedResidualTargetConfig`).

    Returns
    -------
    SwingUpDiagram
    """
    if not (isinstance(period_s, float | int) and period_s > 0):
        raise ValueError(f"period_s: expected a value > 0 [s], received {period_s!r}")
    if not isinstance(stabilizer, TrajectoryStabilizer):
        raise ValueError(f"stabilizer: expected TrajectoryStabilizer, received {type(stabilizer).__name__}")
    encoder = EncoderConfig(period_s=period_s) if encoder is None else encoder
    estimator = FiniteDifferenceConfig(period_s=period_s) if estimator is None else estimator
    for name, cfg in (("encoder", encoder), ("estimator", estimator)):
        if abs(cfg.period_s - period_s) > 1e-12:
            raise ValueError(f"{name}.period_s: expected {period_s} (the control period), received {cfg.period_s}")
    builder = DiagramBuilder()
    plant, _ = AddMultibodyPlantSceneGraph(builder, time_step=period_s)
    add_pendubot(plant, true_parameters)
    plant.Finalize()
    n = plant.num_positions()
    encoder_system = builder.AddSystem(JointEncoder(n, encoder))
    estimator_system = builder.AddSystem(FiniteDifferenceEstimator(n, estimator))
    controller = builder.AddSystem(CollocatedPFLController(nominal_plant, nominal_context))
    builder.AddSystem(stabilizer)
    m = controller.torque_limits.size
    builder.Connect(plant.get_state_output_port(), encoder_system.get_plant_state_input_port())
    builder.Connect(
        encoder_system.get_measured_position_output_port(), estimator_system.get_measured_position_input_port()
    )
    estimate = estimator_system.get_estimated_state_output_port()
    builder.Connect(estimate, stabilizer.get_estimated_state_input_port())
    builder.Connect(estimate, controller.get_estimated_state_input_port())
    command = stabilizer.get_acceleration_command_output_port()
    builder.Connect(command, controller.get_acceleration_command_input_port())
    builder.Connect(controller.get_actuation_output_port(), plant.get_actuation_input_port())
    learner = None
    if residual_gp is None:
        residual = builder.AddSystem(ConstantVectorSource(np.zeros(m))).get_output_port()
    else:
        target = builder.AddSystem(
            ActuatedResidualTarget(
                nominal_plant,
                nominal_context,
                ActuatedResidualTargetConfig(period_s, estimator_system.lag, acceleration_input),
            )
        )
        learner = builder.AddSystem(
            GaussianProcessResidualLearner(residual_gp, ResidualLearnerConfig(period_s=period_s, learn=learn_residual))
        )
        query = builder.AddSystem(Multiplexer([2 * n, m]))
        builder.Connect(estimator_system.get_sample_output_port(), target.get_sample_input_port())
        builder.Connect(estimator_system.get_sample_valid_output_port(), target.get_sample_valid_input_port())
        builder.Connect(controller.get_actuation_output_port(), target.get_applied_actuation_input_port())
        builder.Connect(command, target.get_acceleration_command_input_port())
        builder.Connect(target.get_training_input_output_port(), learner.get_training_input_input_port())
        builder.Connect(target.get_training_target_output_port(), learner.get_training_target_input_port())
        builder.Connect(target.get_training_valid_output_port(), learner.get_training_valid_input_port())
        builder.Connect(estimate, query.get_input_port(0))
        builder.Connect(command, query.get_input_port(1))
        builder.Connect(query.get_output_port(0), learner.get_query_input_port())
        residual = learner.get_prediction_output_port()
    builder.Connect(residual, controller.get_residual_input_port())
    logs = {
        "state_log": LogVectorOutput(plant.get_state_output_port(), builder, period_s),
        "measured_log": LogVectorOutput(encoder_system.get_measured_position_output_port(), builder, period_s),
        "actuation_log": LogVectorOutput(controller.get_actuation_output_port(), builder, period_s),
        "residual_log": LogVectorOutput(residual, builder, period_s),
        "command_log": LogVectorOutput(command, builder, period_s),
        "reference_log": LogVectorOutput(stabilizer.get_reference_state_output_port(), builder, period_s),
        "saturated_log": LogVectorOutput(controller.get_saturated_output_port(), builder, period_s),
    }
    diagram = builder.Build()
    return SwingUpDiagram(diagram, plant, controller, stabilizer, learner, **logs)
