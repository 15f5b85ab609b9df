"""One Pendubot swing-up trial: true discrete plant, sensing, collocated PFL + plan stabilizer, online ε_a.

:func:`build_swingup_diagram` takes one picklable :class:`SwingUpTrialConfig` (as
:func:`~fl_drake.diagrams.build_tracking_diagram` takes its config) and names every system. Signal flow (one control
period Tc; every block is a direct-feedthrough function of its input plus its own memory, so the torque at t_k uses
q_k)::

    plant ─state─▶ encoder ─q─▶ [delay, position noise] ─▶ estimator ─(q, q̇)_k─▶ [velocity noise] ─▶ stabilizer
      ▲                                                        │ sample (q, q̇, q̈)_{k−lag}          │ u_k
      │                                                        ▼                                   ▼
      │                              residual_target ◀── (q̂, τ, u, saturated)_k ── controller (PFL) ◀── ε_a
      │                                    │ X, Y_a of step k − lag                     │ τ_k        ▲
      │                                    ▼                                            ▼            │
      │                                 learner ◀── query (q̂_k, u_k) ──────────────────┘     prediction (ZOH)
      └── [friction, pulses] ── [torque response, torque noise, rotor padding] ◀── τ_k

The learner's update at t_k adds the pair of step k − lag and predicts ε_a at (q̂_k, u_k); that prediction is held
and acts from step k + 1 on. The target pairs each sample with the actuation that acted over its step, so the
one-step hold does not corrupt the pairs. The bracketed stages are the :class:`~fl_drake.Disturbances` of the trial
(:mod:`fl_drake.diagrams.disturbances`): conditions the controller is not told about. The residual target pairs the
sample with the *commanded* actuation: a torque disturbance after it is part of what ε_a must learn.

The controller's nominal plant is built from ``nominal_parameters`` (a continuous plant outside the Diagram); the true
plant from ``true_parameters`` scaled by ``Disturbances.plant_scaling``, with the reflected rotor inertia of
``Disturbances.rotor_inertia``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, Multiplexer, VectorLogSink

from fl_drake import _validation as v
from fl_drake.config.disturbances import Disturbances
from fl_drake.controller.partial_feedback_linearization import CollocatedPFLController
from fl_drake.controller.trajectory_stabilizer import TrajectoryStabilizer
from fl_drake.diagrams.disturbances import (
    add_actuation_disturbances,
    add_generalized_force_disturbances,
    add_measurement_disturbances,
    add_velocity_noise,
)
from fl_drake.experiments.pendubot_settings import TrialSettings
from fl_drake.learning import OnlineGaussianProcess
from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.planning.stabilization import FeedbackSchedule
from fl_drake.residual.actuated_residual_target import ActuatedResidualTarget, ActuatedResidualTargetConfig
from fl_drake.residual.finite_difference import FiniteDifferenceEstimator
from fl_drake.residual.gp_residual_learner import GaussianProcessResidualLearner, ResidualLearnerConfig
from fl_drake.world.joint_encoder import JointEncoder
from fl_drake.world.plant_disturbances import add_rotor_actuators, apply_rotor_inertia, scaled_pendubot_parameters

__all__ = ["SwingUpDiagram", "SwingUpTrialConfig", "build_swingup_diagram", "nominal_pendubot_plant"]


@dataclass(frozen=True, kw_only=True)
class SwingUpTrialConfig:
    """Everything :func:`build_swingup_diagram` needs, as plain picklable data (keyword arguments only).

    The robot the trial runs on, the plan it follows and the GP it starts from are the trial's own; how it senses,
    estimates and learns ε_a is the :class:`~fl_drake.experiments.pendubot_settings.TrialSettings` it shares with
    the loop and the policy (``settings``).

    Parameters
    ----------
    true_parameters : PendubotParameters
        The simulated Pendubot (before ``disturbances.plant_scaling``).
    nominal_parameters : PendubotParameters
        The controller's model (e.g. perturbed by the mismatch).
    schedule : FeedbackSchedule
        The plan and its gains as arrays (:func:`fl_drake.planning.swing_up_feedback`).
    settings : TrialSettings
        Period, stated sensor, estimator and ε_a training-pair choices (``acceleration_input``, ``state_source``,
        ``skip_saturated``); stored resolved (:meth:`~fl_drake.experiments.pendubot_settings.TrialSettings.resolved`:
        the estimator None → the sensor-aware rule).
    actuated_gp : OnlineGaussianProcess or None
        Initial ε_a GP, input (q, q̇, q̈_a or u) (5,), output (1,) [N·m]; None = no ε_a (a zero residual).
    learn_online : bool
        Whether the ε_a learner adds samples during the trial (False = prediction from ``actuated_gp`` only).
    disturbances : Disturbances
        Conditions the controller is not told about.
    seed : int
        Seed of the encoder's noise (>= 0); the disturbances carry their own.
    """

    true_parameters: PendubotParameters
    nominal_parameters: PendubotParameters
    schedule: FeedbackSchedule
    settings: TrialSettings = field(default_factory=TrialSettings)
    actuated_gp: OnlineGaussianProcess | None = None
    learn_online: bool = True
    disturbances: Disturbances = field(default_factory=Disturbances)
    seed: int = 0

    def __post_init__(self) -> None:
        o = type(self).__name__
        v.instance(o, "true_parameters", self.true_parameters, PendubotParameters)
        v.instance(o, "nominal_parameters", self.nominal_parameters, PendubotParameters)
        v.instance(o, "schedule", self.schedule, FeedbackSchedule)
        v.instance(o, "settings", self.settings, TrialSettings)
        object.__setattr__(self, "settings", self.settings.trial_settings.resolved())
        v.instance(o, "actuated_gp", self.actuated_gp, OnlineGaussianProcess, optional=True)
        if self.actuated_gp is not None and (self.actuated_gp.input_dim, self.actuated_gp.output_dim) != (5, 1):
            raise v.fail(o, "actuated_gp", "a GP with input_dim 5 and output_dim 1", self.actuated_gp)
        object.__setattr__(self, "learn_online", v.boolean(o, "learn_online", self.learn_online))
        v.instance(o, "disturbances", self.disturbances, Disturbances)
        object.__setattr__(self, "seed", v.integer(o, "seed", self.seed, 0))
        self.disturbances.delay_steps(self.period_s)

    # What build_swingup_diagram reads of the settings.
    period_s = property(lambda self: self.settings.period_s, doc="Control and plant period Tc [s] (``settings``).")
    sensing = property(lambda self: self.settings.sensing, doc="The stated sensor (``settings``).")
    estimator = property(lambda self: self.settings.estimator, doc="The resolved estimator (``settings``).")
    actuated = property(lambda self: self.settings.actuated, doc="ε_a training-pair settings (``settings``).")


@dataclass(frozen=True)
class SwingUpDiagram:
    """The built trial and handles to its parts.

    Attributes
    ----------
    diagram : Diagram
        The whole trial, named ``"swingup"``; exported outputs ``plant_state`` (4,), ``actuation`` (1,) [N·m]
        (the controller's saturated command) and ``reference_state`` (4,).
    plant : MultibodyPlant
        The true (simulated) discrete plant, ``"plant"``.
    nominal_plant : MultibodyPlant
        The controller's continuous nominal plant (not in the Diagram).
    nominal_context : Context
        Its context (the nominal parameters).
    controller : CollocatedPFLController
        ``"controller"``.
    stabilizer : TrajectoryStabilizer
        ``"stabilizer"``.
    encoder, estimator : LeafSystem
        ``"encoder"``, ``"estimator"``.
    target, learner : LeafSystem or None
        ``"residual_target"`` and ``"learner"`` (None without ε_a).
    loggers : Mapping[str, VectorLogSink]
        At Tc: ``"state"`` (4, true plant), ``"measured"`` (2, what the estimator receives), ``"torque"`` (1, the
        commanded saturated torque), ``"residual"`` (1, ε_a acting), ``"command"`` (1, u), ``"reference"`` (4),
        ``"saturated"`` (1).
    scene_graph : SceneGraph or None
        Present when a Meshcat was given.
    config : SwingUpTrialConfig
        The configuration used.
    """

    diagram: Diagram
    plant: MultibodyPlant
    nominal_plant: MultibodyPlant
    nominal_context: Context
    controller: CollocatedPFLController
    stabilizer: TrajectoryStabilizer
    encoder: JointEncoder
    estimator: FiniteDifferenceEstimator
    target: ActuatedResidualTarget | None
    learner: GaussianProcessResidualLearner | None
    loggers: Mapping[str, VectorLogSink]
    scene_graph: SceneGraph | None
    config: SwingUpTrialConfig


def nominal_pendubot_plant(parameters: PendubotParameters) -> tuple[MultibodyPlant, Context]:
    """The controller's continuous Pendubot plant of ``parameters`` and its default context.

    Parameters
    ----------
    parameters : PendubotParameters
        The nominal model.
    """
    plant = MultibodyPlant(0.0)
    add_pendubot(plant, parameters)
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


def _named(builder: DiagramBuilder, system, name: str):
    builder.AddSystem(system)
    system.set_name(name)
    return system


def _true_plant(builder: DiagramBuilder, config: SwingUpTrialConfig, scene_graph: SceneGraph | None
                ) -> MultibodyPlant:
    d = config.disturbances
    plant = MultibodyPlant(config.period_s)
    plant.set_name("plant")
    if scene_graph is not None:
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    add_pendubot(plant, scaled_pendubot_parameters(config.true_parameters, d.plant_scaling.pendubot))
    add_rotor_actuators(plant, d)
    plant.Finalize()
    apply_rotor_inertia(plant, d)
    builder.AddSystem(plant)
    return plant


def _sensing(builder: DiagramBuilder, config: SwingUpTrialConfig, plant: MultibodyPlant):
    tc = config.period_s
    encoder = _named(builder, JointEncoder(2, config.sensing, period_s=tc, seed=config.seed), "encoder")
    builder.Connect(plant.get_state_output_port(), encoder.get_plant_state_input_port())
    measured = add_measurement_disturbances(builder, encoder.get_measured_position_output_port(),
                                            config.disturbances, tc)
    estimator = _named(builder, FiniteDifferenceEstimator(2, config.estimator, period_s=tc), "estimator")
    builder.Connect(measured, estimator.get_measured_position_input_port())
    estimate = add_velocity_noise(builder, estimator.get_estimated_state_output_port(), config.disturbances, tc)
    return encoder, estimator, measured, estimate


def build_swingup_diagram(config: SwingUpTrialConfig, meshcat: Meshcat | None = None) -> SwingUpDiagram:
    """Build one swing-up trial (see the module docstring for the wiring and timing).

    Parameters
    ----------
    config : SwingUpTrialConfig
        Plants, plan and gains, ε_a, sensing and disturbances.
    meshcat : Meshcat, optional
        If given, a SceneGraph and a MeshcatVisualizer show the true plant.

    Returns
    -------
    SwingUpDiagram
        The Diagram and its named parts; the plant starts at rest hanging down (its default state).
    """
    v.instance("build_swingup_diagram", "config", config, SwingUpTrialConfig)
    tc, d = config.period_s, config.disturbances
    builder = DiagramBuilder()
    scene_graph = _named(builder, SceneGraph(), "scene_graph") if meshcat is not None else None
    plant = _true_plant(builder, config, scene_graph)
    nominal, nominal_context = nominal_pendubot_plant(config.nominal_parameters)
    encoder, estimator, measured, estimate = _sensing(builder, config, plant)
    s = config.schedule
    stabilizer = _named(builder, TrajectoryStabilizer(s.times, s.states, s.commands, s.gains, s.goal_state,
                                                      s.goal_gain), "stabilizer")
    controller = _named(builder, CollocatedPFLController(nominal, nominal_context), "controller")
    builder.Connect(estimate, stabilizer.get_estimated_state_input_port())
    builder.Connect(estimate, controller.get_estimated_state_input_port())
    command = stabilizer.get_acceleration_command_output_port()
    builder.Connect(command, controller.get_acceleration_command_input_port())
    actuation = controller.get_actuation_output_port()
    limits = (config.true_parameters.torque_limit,)
    builder.Connect(add_actuation_disturbances(builder, actuation, plant, d, tc, limits),
                    plant.get_actuation_input_port())
    force = add_generalized_force_disturbances(builder, plant, d)
    if force is not None:
        builder.Connect(force, plant.get_applied_generalized_force_input_port())
    target = learner = None
    if config.actuated_gp is None:
        residual = _named(builder, ConstantVectorSource(np.zeros(1)), "zero_residual").get_output_port()
    else:
        a = config.actuated
        target = _named(builder, ActuatedResidualTarget(nominal, nominal_context, ActuatedResidualTargetConfig
                                                        .for_estimator(config.estimator, tc, a,
                                                                       config.sensing.delay_steps(tc))),
                        "residual_target")
        learner = _named(builder, GaussianProcessResidualLearner(config.actuated_gp, ResidualLearnerConfig(
            period_s=tc, learn=config.learn_online)), "learner")
        query = _named(builder, Multiplexer([4, 1]), "query")
        builder.Connect(estimator.get_sample_output_port(), target.get_sample_input_port())
        builder.Connect(estimator.get_sample_valid_output_port(), target.get_sample_valid_input_port())
        builder.Connect(estimate, target.get_applied_state_input_port())
        builder.Connect(actuation, target.get_applied_actuation_input_port())
        builder.Connect(command, target.get_acceleration_command_input_port())
        builder.Connect(controller.get_saturated_output_port(), target.get_applied_saturated_input_port())
        builder.Connect(target.get_training_input_output_port(), learner.get_training_input_input_port())
        builder.Connect(target.get_training_target_output_port(), learner.get_training_target_input_port())
        builder.Connect(target.get_training_valid_output_port(), learner.get_training_valid_input_port())
        builder.Connect(estimate, query.get_input_port(0))
        builder.Connect(command, query.get_input_port(1))
        builder.Connect(query.get_output_port(0), learner.get_query_input_port())
        residual = learner.get_prediction_output_port()
    builder.Connect(residual, controller.get_residual_input_port())
    logged = {"state": plant.get_state_output_port(), "measured": measured, "torque": actuation,
              "residual": residual, "command": command, "reference": stabilizer.get_reference_state_output_port(),
              "saturated": controller.get_saturated_output_port()}
    loggers = {}
    for name, port in logged.items():
        sink = _named(builder, VectorLogSink(port.size(), tc), f"log_{name}")
        builder.Connect(port, sink.get_input_port())
        loggers[name] = sink
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(actuation, "actuation")
    builder.ExportOutput(stabilizer.get_reference_state_output_port(), "reference_state")
    if scene_graph is not None:
        builder.Connect(plant.get_geometry_pose_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
        builder.Connect(scene_graph.get_query_output_port(), plant.get_geometry_query_input_port())
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("swingup")
    return SwingUpDiagram(diagram=diagram, plant=plant, nominal_plant=nominal, nominal_context=nominal_context,
                          controller=controller, stabilizer=stabilizer, encoder=encoder, estimator=estimator,
                          target=target, learner=learner, loggers=loggers, scene_graph=scene_graph, config=config)
