"""The tracking Diagram of learned feedback linearization: true plant, sensing, FL controller, learner, loggers.

Signal flow at one control period Tc (all discrete systems tick at ``t_k = k Tc``)::

    plant ─state─▶ encoder ─q_meas─▶ estimator ─(q, q̇)_k─▶ controller ─τ_k─▶ plant (acts over k → k+1)
      │                                 │ sample (q, q̇, q̈)_{k-lag}      ▲ ε_k  │ u_k, saturated_k
      └─▶ friction (true plant only)    ▼                               │      ▼
                                   residual target ◀── records (q̂, q̂̇, u, ε, sat) stored at every tick
                                        │ X, Y, valid of step k - lag
                                        ▼
                                   GP learner ◀── query (q̂_k, q̂̇_k, u_k) (from the target);  prediction ε (ZOH)

The encoder, estimator and controller are direct feedthrough within a tick, so ``τ_k`` is computed from ``q_k`` and
acts over the step ``k → k+1``. The learner's prediction is a discrete state: the ε applied over step k is the
prediction made at ``t_{k-1}`` at the query of step k - 1 (one period old), and the residual target pairs each
acceleration with the ε (and u) that actually acted.

GP input scaling (:class:`LearnerOptions`): ``q`` and ``q̇`` per joint by the task's range; the acceleration block by
*one common scale*, the task's largest acceleration range. With the paper's input ``X = (q, q̇, q̈)`` and queries at
``(q, q̇, u)`` the data and the queries differ, before anything is learned, by ``q̈ - u = -M⁻¹(ΔM u + Δn)``, a gap that
``M⁻¹`` spreads over all joints (8 rad/s² RMS on the iiwa's resting joint 7); per-joint scales made it ≈ 9
lengthscales there and the GP never started learning (nominal/learned 1.0 on every joint), the common scale learns to
the oracle (nominal/learned 109-361 on joints 1-6, ideal encoder, 20 s; numbers and command in
:mod:`fl_drake.experiments.iiwa_tracking`).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, SceneGraph
from pydrake.multibody.parsing import Parser
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import ConstantVectorSource, VectorLogSink

from fl_drake._validation import _check_choice, _positive
from fl_drake.diagrams.residual_gp import (
    ACCELERATION_SCALES,
    LearnerOptions,
    residual_gp_for_task,
)
from fl_drake.models import IIWA7_END_EFFECTOR_FRAME, add_iiwa7, register_model_package
from fl_drake.perturbation import ParameterPerturbation, perturb_inertial_parameters
from fl_drake.systems.feedback_linearization import FeedbackLinearizationController, FLGains
from fl_drake.systems.finite_difference import FiniteDifferenceConfig, FiniteDifferenceEstimator
from fl_drake.systems.gp_residual_learner import GaussianProcessResidualLearner, ResidualLearnerConfig
from fl_drake.systems.joint_encoder import EncoderConfig, JointEncoder
from fl_drake.systems.joint_friction import FrictionParameters, JointFriction
from fl_drake.systems.residual_targets import ResidualTargetConfig, TorqueResidualTarget
from fl_drake.systems.trajectory_source import SinusoidalTrajectory, SinusoidalTrajectoryConfig

__all__ = ["ACCELERATION_SCALES", "CONTROLLERS", "LearnerOptions", "TrackingDiagram", "TrackingDiagramConfig",
           "build_tracking_diagram"]

CONTROLLERS = ("nominal", "learned", "oracle", "pd")
_DISTRIBUTIONS = ("uniform", "signs")


@dataclass(frozen=True)
class TrackingDiagramConfig:
    """Everything :func:`build_tracking_diagram` needs.

    Parameters
    ----------
    trajectory : SinusoidalTrajectoryConfig
        Desired motion (one sinusoid per joint; its size must equal the model's number of joints).
    controller : {"nominal", "learned", "oracle", "pd"}
        FL on the perturbed model (ε = 0), FL on the perturbed model + online GP ε, FL on the true inertial model
        (unmodeled friction, if any, stays unmodeled), or PD with nominal gravity compensation.
    mismatch : float
        Relative error of every inertial parameter of the nominal model, in [0, 1) (ignored by "oracle").
    seed : int
        Seed of the perturbation (>= 0).
    perturbation_distribution : {"signs", "uniform"}
        "signs": every mass, COM coordinate and principal second moment off by exactly ±mismatch (the paper's
        "deviation of about 20 %"); "uniform": each off by a uniform draw in [-mismatch, mismatch].
    control_period_s : float
        Tc [s] of the plant (discrete, ``time_step = Tc``), encoder, estimator, target and learner.
    gains : FLGains
        Outer-loop PD gains.
    encoder : EncoderConfig, optional
        Encoder model (its period must equal ``control_period_s``); None = ideal.
    estimator : FiniteDifferenceConfig, optional
        Differentiation (its period must equal ``control_period_s``); None = central differences.
    friction : FrictionParameters, optional
        Unmodeled joint friction of the true plant; None = none.
    learner : LearnerOptions
        GP options (used by "learned").
    model_path : str or Path, optional
        A URDF/SDF model file to use instead of the iiwa 7 (fully actuated, one actuator per joint).
    model_builder : callable, optional
        ``f(plant) -> ModelInstanceIndex`` adding the robot to an unfinalized plant (welding its base); called once
        for the true and once for the nominal plant. Mutually exclusive with ``model_path``.
    weld_frame : str, optional
        With ``model_path``: the frame to weld to the world (None = the file fixes its own base).
    end_effector_frame : str, optional
        Frame whose origin path is reported; None = ``iiwa_link_ee`` for the default model, else the last body.
    log_period_s : float, optional
        Logger period [s]; None = ``control_period_s``.
    log_training : bool
        Also log the training pairs (X, Y, valid) of the learned controller.
    """

    trajectory: SinusoidalTrajectoryConfig = field(default_factory=SinusoidalTrajectoryConfig.iiwa_default)
    controller: str = "learned"
    mismatch: float = 0.2
    seed: int = 0
    perturbation_distribution: str = "signs"
    control_period_s: float = 1e-3
    gains: FLGains = field(default_factory=FLGains)
    encoder: EncoderConfig | None = None
    estimator: FiniteDifferenceConfig | None = None
    friction: FrictionParameters | None = None
    learner: LearnerOptions = field(default_factory=LearnerOptions)
    model_path: str | Path | None = None
    model_builder: Callable[[MultibodyPlant], ModelInstanceIndex] | None = None
    weld_frame: str | None = None
    end_effector_frame: str | None = None
    log_period_s: float | None = None
    log_training: bool = False

    def __post_init__(self) -> None:
        owner = "TrackingDiagramConfig"
        if not isinstance(self.trajectory, SinusoidalTrajectoryConfig):
            raise ValueError(f"{owner}.trajectory: expected a SinusoidalTrajectoryConfig, received {self.trajectory!r}")
        _check_choice(owner, "controller", self.controller, CONTROLLERS)
        m = self.mismatch
        if isinstance(m, bool) or not isinstance(m, int | float) or not (math.isfinite(m) and 0.0 <= m < 1.0):
            raise ValueError(f"{owner}.mismatch: expected a value in [0, 1), received {m!r}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int | np.integer) or self.seed < 0:
            raise ValueError(f"{owner}.seed: expected an int >= 0, received {self.seed!r}")
        _check_choice(owner, "perturbation_distribution", self.perturbation_distribution, _DISTRIBUTIONS)
        period = _positive(owner, "control_period_s", self.control_period_s)
        for name, cls in (("gains", FLGains), ("learner", LearnerOptions)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{owner}.{name}: expected a {cls.__name__}, received {getattr(self, name)!r}")
        for name, cls in (("encoder", EncoderConfig), ("estimator", FiniteDifferenceConfig)):
            value = getattr(self, name)
            if value is None:
                continue
            if not isinstance(value, cls):
                raise ValueError(f"{owner}.{name}: expected a {cls.__name__} or None, received {value!r}")
            if not math.isclose(value.period_s, period, rel_tol=1e-12):
                raise ValueError(f"{owner}.{name}.period_s: expected control_period_s = {period!r}, "
                                 f"received {value.period_s!r}")
        if self.friction is not None and not isinstance(self.friction, FrictionParameters):
            raise ValueError(f"{owner}.friction: expected FrictionParameters or None, received {self.friction!r}")
        if self.model_path is not None and self.model_builder is not None:
            raise ValueError(f"{owner}.model_builder: expected None when model_path is given, received a callable")
        if self.model_builder is not None and not callable(self.model_builder):
            raise ValueError(f"{owner}.model_builder: expected a callable or None, received {self.model_builder!r}")
        if self.model_path is not None and not Path(self.model_path).is_file():
            raise ValueError(f"{owner}.model_path: expected an existing model file, received {str(self.model_path)!r}")
        if self.log_period_s is not None:
            _positive(owner, "log_period_s", self.log_period_s)


@dataclass(frozen=True)
class TrackingDiagram:
    """The built Diagram and handles to its parts (see :func:`build_tracking_diagram`).

    Attributes
    ----------
    diagram : Diagram
        The complete system; exported ports ``plant_state`` (2n), ``actuation`` (n), ``desired_state`` (3n).
    plant : MultibodyPlant
        The simulated (true) plant, discrete with ``time_step = Tc``.
    instance : ModelInstanceIndex
        The robot's model instance in ``plant``.
    nominal_plant : MultibodyPlant
        The controller's model (continuous, not in the Diagram).
    nominal_context : Context
        Context of ``nominal_plant`` holding the nominal parameters (a copy; the controller owns its own).
    controller, encoder, estimator, trajectory : LeafSystem
        The named systems ("controller", "encoder", "estimator", "trajectory").
    friction, target, learner : LeafSystem or None
        "friction" (with friction), "residual_target" and "learner" (learned controller only).
    loggers : Mapping[str, VectorLogSink]
        "state" (2n: plant q, v), "desired" (3n), "torque" (n, generalized order), "correction" (n: ε applied),
        "commanded_acceleration" (n), and with ``log_training`` "training_input", "training_target",
        "training_valid".
    perturbation : ParameterPerturbation or None
        True vs nominal parameters (None for the oracle).
    initial_state : numpy.ndarray
        ``(2n,)`` plant state at t = 0: the trajectory's initial point (at rest).
    end_effector_frame : str
        The frame whose path the experiments report.
    scene_graph : SceneGraph or None
        Present when a Meshcat was given.
    config : TrackingDiagramConfig
        The configuration used.
    """

    diagram: Diagram
    plant: MultibodyPlant
    instance: ModelInstanceIndex
    nominal_plant: MultibodyPlant
    nominal_context: Context
    controller: FeedbackLinearizationController
    encoder: JointEncoder
    estimator: FiniteDifferenceEstimator
    trajectory: SinusoidalTrajectory
    friction: JointFriction | None
    target: TorqueResidualTarget | None
    learner: GaussianProcessResidualLearner | None
    loggers: Mapping[str, VectorLogSink]
    perturbation: ParameterPerturbation | None
    initial_state: np.ndarray
    end_effector_frame: str
    scene_graph: SceneGraph | None
    config: TrackingDiagramConfig

    def set_initial_state(self, context: Context) -> None:
        """Put the plant of a root context of :attr:`diagram` at :attr:`initial_state`.

        Parameters
        ----------
        context : Context
            A root context of :attr:`diagram` (modified in place).
        """
        self.plant.SetPositionsAndVelocities(self.plant.GetMyMutableContextFromRoot(context), self.initial_state)


def _add_model(plant: MultibodyPlant, config: TrackingDiagramConfig) -> ModelInstanceIndex:
    if config.model_builder is not None:
        instance = config.model_builder(plant)
        if not isinstance(instance, ModelInstanceIndex):
            raise ValueError(f"TrackingDiagramConfig.model_builder: expected a callable returning a "
                             f"ModelInstanceIndex, received {instance!r}")
        return instance
    if config.model_path is None:
        return add_iiwa7(plant)
    parser = Parser(plant)
    register_model_package(parser)
    instances = parser.AddModels(str(config.model_path))
    if len(instances) != 1:
        raise ValueError(f"TrackingDiagramConfig.model_path: expected a file with one model, "
                         f"received {len(instances)} models")
    if config.weld_frame is not None:
        plant.WeldFrames(plant.world_frame(), plant.GetFrameByName(config.weld_frame, instances[0]))
    return instances[0]


def _end_effector(plant: MultibodyPlant, instance: ModelInstanceIndex, config: TrackingDiagramConfig) -> str:
    if config.end_effector_frame is not None:
        if not plant.HasFrameNamed(config.end_effector_frame, instance):
            raise ValueError(f"TrackingDiagramConfig.end_effector_frame: expected a frame of the model, "
                             f"received {config.end_effector_frame!r}")
        return config.end_effector_frame
    if config.model_path is None and config.model_builder is None:
        return IIWA7_END_EFFECTOR_FRAME
    return plant.get_body(plant.GetBodyIndices(instance)[-1]).body_frame().name()


def build_tracking_diagram(config: TrackingDiagramConfig, meshcat: Meshcat | None = None) -> TrackingDiagram:
    """Build the tracking Diagram of ``config`` (see the module docstring for the wiring and timing).

    Parameters
    ----------
    config : TrackingDiagramConfig
        Model, controller, sensing, learning and logging choices.
    meshcat : Meshcat, optional
        If given, a SceneGraph and a MeshcatVisualizer are added (the model's visual geometry is drawn).

    Returns
    -------
    TrackingDiagram
        The Diagram and its named parts. Use :meth:`TrackingDiagram.set_initial_state` on a fresh root context.

    Raises
    ------
    ValueError
        If the model is not fully actuated or its size differs from the trajectory's.
    """
    if not isinstance(config, TrackingDiagramConfig):
        raise ValueError(f"config: expected a TrackingDiagramConfig, received {type(config).__name__}")
    tc = float(config.control_period_s)
    builder = DiagramBuilder()
    scene_graph = None
    plant = MultibodyPlant(tc)
    plant.set_name("plant")
    if meshcat is not None:
        scene_graph = builder.AddSystem(SceneGraph())
        scene_graph.set_name("scene_graph")
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    instance = _add_model(plant, config)
    plant.Finalize()
    n = plant.num_velocities()
    if plant.num_positions() != n or plant.num_actuated_dofs() != n:
        raise ValueError(f"model: expected a fully actuated model with nq == nv == number of actuators, received "
                         f"nq={plant.num_positions()}, nv={n}, actuators={plant.num_actuated_dofs()}")
    if config.trajectory.num_joints != n:
        raise ValueError(f"TrackingDiagramConfig.trajectory: expected {n} joints (the model's), "
                         f"received {config.trajectory.num_joints}")
    nominal = MultibodyPlant(0.0)
    _add_model(nominal, config)
    nominal.Finalize()
    nominal_context = nominal.CreateDefaultContext()
    perturbation = None
    if config.controller != "oracle":
        perturbation = perturb_inertial_parameters(nominal, nominal_context, config.mismatch, config.seed,
                                                   distribution=config.perturbation_distribution)
    q0, v0, _ = config.trajectory.evaluate(0.0)
    nominal.SetPositions(nominal_context, np.asarray(config.trajectory.center))  # PD inertia posture

    # Timing: the plant (sampled output ports, Drake's default), encoder, estimator and residual target update in
    # the unrestricted phase of a tick, from the same context; the learner updates in the discrete phase after it and
    # reads the target's held pair and query of the same step (no re-evaluation of the sensing chain).
    builder.AddSystem(plant)
    mode = "pd" if config.controller == "pd" else "computed_torque"
    controller = builder.AddSystem(FeedbackLinearizationController(nominal, nominal_context, config.gains, mode))
    controller.set_name("controller")
    trajectory = builder.AddSystem(SinusoidalTrajectory(config.trajectory))
    trajectory.set_name("trajectory")
    estimator_system = FiniteDifferenceEstimator(n, config.estimator or FiniteDifferenceConfig(period_s=tc))
    target = learner = None
    if config.controller == "learned":
        opts = config.learner
        target = builder.AddSystem(TorqueResidualTarget(nominal, nominal_context, ResidualTargetConfig(
            period_s=tc, lag=estimator_system.lag, state_source=opts.state_source,
            acceleration_input=opts.acceleration_input, skip_saturated=opts.skip_saturated)))
        target.set_name("residual_target")
        gp = residual_gp_for_task(config.trajectory, nominal, nominal_context, config.mismatch, config.learner)
        learner = builder.AddSystem(GaussianProcessResidualLearner(gp, ResidualLearnerConfig(period_s=tc)))
        learner.set_name("learner")
    encoder = builder.AddSystem(JointEncoder(n, config.encoder or EncoderConfig(period_s=tc)))
    encoder.set_name("encoder")
    estimator = builder.AddSystem(estimator_system)
    estimator.set_name("estimator")
    if scene_graph is not None:
        builder.Connect(plant.get_geometry_pose_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
        builder.Connect(scene_graph.get_query_output_port(), plant.get_geometry_query_input_port())
    builder.Connect(plant.get_state_output_port(), encoder.get_plant_state_input_port())
    builder.Connect(encoder.get_measured_position_output_port(), estimator.get_measured_position_input_port())
    builder.Connect(estimator.get_estimated_state_output_port(), controller.get_estimated_state_input_port())
    builder.Connect(trajectory.get_desired_state_output_port(), controller.get_desired_state_input_port())
    builder.Connect(controller.get_actuation_output_port(), plant.get_actuation_input_port())

    friction = None
    if config.friction is not None:
        friction = builder.AddSystem(JointFriction(n, config.friction))
        friction.set_name("friction")
        builder.Connect(plant.get_state_output_port(), friction.get_plant_state_input_port())
        builder.Connect(friction.get_generalized_force_output_port(), plant.get_applied_generalized_force_input_port())

    if target is not None and learner is not None:
        builder.Connect(target.get_query_output_port(), learner.get_query_input_port())
        builder.Connect(estimator.get_sample_output_port(), target.get_sample_input_port())
        builder.Connect(estimator.get_sample_valid_output_port(), target.get_sample_valid_input_port())
        builder.Connect(estimator.get_estimated_state_output_port(), target.get_applied_state_input_port())
        builder.Connect(controller.get_commanded_acceleration_output_port(),
                        target.get_applied_acceleration_input_port())
        builder.Connect(controller.get_saturated_output_port(), target.get_applied_saturated_input_port())
        builder.Connect(learner.get_prediction_output_port(), target.get_applied_correction_input_port())
        builder.Connect(learner.get_prediction_output_port(), controller.get_correction_input_port())
        builder.Connect(target.get_training_input_output_port(), learner.get_training_input_input_port())
        builder.Connect(target.get_training_target_output_port(), learner.get_training_target_input_port())
        builder.Connect(target.get_training_valid_output_port(), learner.get_training_valid_input_port())
        correction_port = learner.get_prediction_output_port()
    else:
        zero = builder.AddSystem(ConstantVectorSource(np.zeros(n)))
        zero.set_name("zero_correction")
        builder.Connect(zero.get_output_port(), controller.get_correction_input_port())
        correction_port = zero.get_output_port()

    period = tc if config.log_period_s is None else float(config.log_period_s)
    logged = {
        "state": plant.get_state_output_port(),
        "desired": trajectory.get_desired_state_output_port(),
        "torque": controller.get_generalized_force_output_port(),
        "correction": correction_port,
        "commanded_acceleration": controller.get_commanded_acceleration_output_port(),
    }
    if config.log_training and target is not None:
        logged["training_input"] = target.get_training_input_output_port()
        logged["training_target"] = target.get_training_target_output_port()
        logged["training_valid"] = target.get_training_valid_output_port()
    loggers = {}
    for name, port in logged.items():
        sink = builder.AddSystem(VectorLogSink(port.size(), period))
        sink.set_name(f"log_{name}")
        builder.Connect(port, sink.get_input_port())
        loggers[name] = sink
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(controller.get_actuation_output_port(), "actuation")
    builder.ExportOutput(trajectory.get_desired_state_output_port(), "desired_state")
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("tracking")
    return TrackingDiagram(
        diagram=diagram, plant=plant, instance=instance, nominal_plant=nominal, nominal_context=nominal_context,
        controller=controller, encoder=encoder, estimator=estimator, trajectory=trajectory, friction=friction,
        target=target, learner=learner, loggers=loggers, perturbation=perturbation,
        initial_state=np.concatenate((q0, v0)), end_effector_frame=_end_effector(plant, instance, config),
        scene_graph=scene_graph, config=config,
    )
