"""The tracking Diagram of learned feedback linearization: true plant, sensing, FL law, learner, one logger.

Signal flow at one control period Tc (all sampled systems tick at ``t_k = k Tc``)::

    plant ─state─▶ encoder ─q─▶ [delay, noise] ─▶ estimator ─(q̂, q̂̇)_k─▶ controller ─τ_k─▶ [torque dist.] ─▶ plant
      │                                              & residual    ▲ ε_k      │ u_k, τ requested
      └─▶ friction, pulses (true plant)              target ◀── applied_signals (q̂, q̂̇, u, ε, τ) of every tick
                                                      │ X, Y, valid of step k − lag
                                                      ▼
                          learning_sample [X, Y, valid | query (q̂_k, q̂̇_k, u_k)] ─▶ learner (GP) ─▶ ε (held) ─┘

The paper's blocks and the named systems: the robot is ``plant``; the position measurement is ``encoder`` (a C++
``MatrixGain`` selecting q when the sensor is ideal, else a :class:`~fl_drake.world.JointEncoder`); numerical
differentiation *and* the data point of eq. (10) are one Python system, ``estimator_and_residual_target``
(:class:`~fl_drake.residual.TorqueResidualSampler`, learned controller) or ``estimator``
(:class:`~fl_drake.residual.FiniteDifferenceEstimator`, the others); the GP regression of ε is ``learner``
(:class:`~fl_drake.residual.GaussianProcessResidualLearner`); the FL law ``τ = M̂u + n̂ + ε`` with its outer PD loop is
``controller`` and the desired motion ``trajectory`` (Diagrams of Drake's C++ blocks:
:class:`~fl_drake.controller.fl_law.FeedbackLinearizationLaw`,
:class:`~fl_drake.controller.trajectory_source.SinusoidalTrajectorySource`); ``applied_signals`` and ``learning_sample``
are C++ ``Multiplexer`` s (one port evaluation each for the two Python systems); ``friction``, ``log``. The disturbance
stages come from :mod:`fl_drake.diagrams.disturbances`.

Timing. The discrete plant steps in the unrestricted phase of ``t_k`` (Drake 1.51). The learned controller's two
Python systems update in the *discrete* phase after it, from the same context: the sampler reads the plant's new
``q_{k+1}`` and holds the estimate of step k + 1 (a state output: the controller reads no Python output port), the
record of step k (what the controller applied: the estimate, ``u_k``, ``ε_k``, the requested torque -- all still
held) and the pair of step ``k + 1 − lag``; the learner adds the pair held since ``t_{k−1}`` (of step ``k − lag``) and
predicts at the live query of step k: the ε applied over step k + 1. So ``τ_k`` is computed from ``q_k`` and acts over
``k → k+1``, and every acceleration is paired with the u and ε that produced it. A measurement delay of d periods is
built one period shorter, with samples held before the step (:class:`~fl_drake.residual.TorqueResidualSampler`), so
that the estimate of step k is the measurement of step ``k − d`` for this reader too. The other controllers' estimator
updates in the unrestricted phase, before the plant's step, and outputs ``(q_k, q̇_k)`` by direct feedthrough.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, System
from pydrake.systems.primitives import ConstantVectorSource, Multiplexer, VectorLogSink

from fl_drake import _validation as v
from fl_drake.choices import Controller
from fl_drake.controller.model_change_correction import ModelChangeCorrection
from fl_drake.controller.trajectory_source import SinusoidalTrajectorySource
from fl_drake.diagrams._tracking_stages import FL_LAWS, add_controller, add_logger, add_sensing
from fl_drake.diagrams.disturbances import add_actuation_disturbances, add_generalized_force_disturbances
from fl_drake.diagrams.residual_gp import load_residual_gp, residual_gp_for_task, residual_gp_metadata
from fl_drake.diagrams.tracking_config import TrackingDiagramConfig
from fl_drake.learning import OnlineGaussianProcess
from fl_drake.perturbation import ParameterPerturbation, perturb_inertial_parameters
from fl_drake.residual.finite_difference import FiniteDifferenceEstimator
from fl_drake.residual.gp_residual_learner import GaussianProcessResidualLearner, ResidualLearnerConfig
from fl_drake.residual.residual_targets import ResidualTargetConfig
from fl_drake.residual.torque_residual_sampler import TorqueResidualSampler
from fl_drake.world.joint_friction import JointFriction
from fl_drake.world.plant_disturbances import add_rotor_actuators, apply_body_scaling, apply_rotor_inertia

__all__ = ["CONTROLLERS", "TrackingDiagram", "TrackingDiagramConfig", "build_tracking_diagram"]

CONTROLLERS = tuple(m.value for m in Controller)
"""Deprecated (one release): use :class:`fl_drake.choices.Controller`."""


class _LegacyLogger:
    """``FindLog`` of one signal's rows of the multiplexed logger (:attr:`TrackingDiagram.loggers`)."""

    def __init__(self, logger: VectorLogSink, rows: slice) -> None:
        self._logger, self._rows = logger, rows

    def FindLog(self, context: Context) -> _LegacyLog:  # noqa: N802 - the VectorLogSink name
        log = self._logger.FindLog(context)
        return _LegacyLog(log.sample_times().copy(), log.data()[self._rows].copy())


@dataclass(frozen=True)
class _LegacyLog:
    times: np.ndarray
    rows: np.ndarray

    def sample_times(self) -> np.ndarray:
        return self.times

    def data(self) -> np.ndarray:
        return self.rows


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
        Context of ``nominal_plant`` holding the nominal parameters (a copy; the controller holds its own).
    controller, encoder, estimator, trajectory : System
        The named systems ``controller``, ``encoder``, ``estimator``, ``trajectory``. With the learned controller
        the estimator is a :class:`~fl_drake.residual.TorqueResidualSampler` (estimator and residual target fused).
    target, learner : System or None
        The residual target (the fused ``estimator``) and the ``learner`` (learned controller only).
    logger : VectorLogSink
        ``log``: one logger of the multiplexed signals of :attr:`log_layout`.
    log_layout : Mapping[str, slice]
        Rows of the logger: ``state`` (2n: plant q, v), ``desired`` (3n), ``torque`` (n, generalized order,
        clipped), ``correction`` (n: ε applied), ``commanded_acceleration`` (n; zero for adaptive and drake_idc).
    training_logger : VectorLogSink or None
        ``log_training`` (with ``log_training``): ``training_input`` (3n), ``training_target`` (n),
        ``training_valid`` (1): row k is the pair held during step k, the one the learner adds at ``t_k``.
    perturbation : ParameterPerturbation or None
        True vs nominal parameters (None for the oracle).
    initial_state : numpy.ndarray
        ``(2n,)`` plant state at t = 0: the trajectory's initial point (at rest).
    end_effector_frame : str
        The frame whose path the experiments report.
    gp_metadata : dict
        What the learner's GP is for (:func:`~fl_drake.diagrams.residual_gp_metadata`).
    scene_graph : SceneGraph or None
        Present when a Meshcat was given.
    config : TrackingDiagramConfig
        The resolved configuration used.
    """

    diagram: Diagram
    plant: MultibodyPlant
    instance: ModelInstanceIndex
    nominal_plant: MultibodyPlant
    nominal_context: Context
    controller: System
    encoder: System
    estimator: FiniteDifferenceEstimator | TorqueResidualSampler
    trajectory: System
    target: TorqueResidualSampler | None
    learner: GaussianProcessResidualLearner | None
    logger: VectorLogSink
    log_layout: Mapping[str, slice]
    training_logger: VectorLogSink | None
    perturbation: ParameterPerturbation | None
    initial_state: np.ndarray
    end_effector_frame: str
    gp_metadata: dict
    scene_graph: SceneGraph | None
    config: TrackingDiagramConfig

    def set_initial_state(self, context: Context) -> None:
        """Put the plant of a fresh root context at :attr:`initial_state` and apply the true-plant scaling.

        Parameters
        ----------
        context : Context
            A root context of :attr:`diagram` (modified in place).
        """
        plant_context = self.plant.GetMyMutableContextFromRoot(context)
        self.plant.SetPositionsAndVelocities(plant_context, self.initial_state)
        scaling = self.config.disturbances.plant_scaling
        if len(scaling):
            apply_body_scaling(self.plant, plant_context, scaling)

    def attach_payload(self, context: Context) -> None:
        """Add the config's payload to the true plant in ``context`` (call at ``payload.attach_at_s``).

        Parameters
        ----------
        context : Context
            The root context of a simulation of :attr:`diagram` (modified in place).
        """
        if self.config.payload is None:
            raise ValueError("attach_payload: expected a TrackingDiagramConfig with a payload, received none")
        self.config.payload.attach(self.plant, self.plant.GetMyMutableContextFromRoot(context))

    def logs(self, context: Context) -> dict[str, np.ndarray]:
        """The logged signals of a simulated root context: ``"t"`` (N,) and one (N, size) array per signal.

        Row k holds the values of tick k: the plant state ``x_k``, the torque ``τ_k`` and correction ``ε_k`` that act
        over ``k → k+1``; with ``log_training``, the pair the learner adds at ``t_k`` (sample of step ``k − lag``).

        Parameters
        ----------
        context : Context
            The root context the simulation ran in.
        """
        log = self.logger.FindLog(context)
        data = log.data().T
        out = {"t": log.sample_times().copy()}
        out.update({name: data[:, rows].copy() for name, rows in self.log_layout.items()})
        if self.training_logger is not None:
            # The logger samples before the updates of a tick: it sees the pair held since the previous tick's
            # discrete update, the one the learner adds at t_k.
            training = self.training_logger.FindLog(context).data().T
            n = self.plant.num_velocities()
            out["training_input"] = training[:, :3 * n]
            out["training_target"] = training[:, 3 * n:4 * n]
            out["training_valid"] = training[:, 4 * n]
        return out

    @property
    def loggers(self) -> dict[str, _LegacyLogger]:
        """Deprecated (use :meth:`logs`): one logger-like view per signal, ``FindLog(context)`` → ``sample_times()``,
        ``data()`` (rows = the signal, columns = ticks), as the per-signal loggers of earlier releases gave."""
        warnings.warn("TrackingDiagram.loggers is deprecated: use TrackingDiagram.logs(context)", DeprecationWarning,
                      stacklevel=2)
        return {name: _LegacyLogger(self.logger, rows) for name, rows in self.log_layout.items()}

    def gp(self, context: Context) -> OnlineGaussianProcess | None:
        """The learner's live GP in a root context (None without a learner); ``.copy()`` it to keep a snapshot.

        Parameters
        ----------
        context : Context
            A root context of :attr:`diagram`.
        """
        if self.learner is None:
            return None
        return self.learner.gp_in(self.learner.GetMyContextFromRoot(context))


def build_tracking_diagram(config: TrackingDiagramConfig, meshcat: Meshcat | None = None) -> TrackingDiagram:
    """Build the tracking Diagram of ``config`` (see the module docstring for the wiring and timing).

    Parameters
    ----------
    config : TrackingDiagramConfig
        Model, controller, sensing, learning, disturbances and logging (an
        :class:`~fl_drake.experiments.IiwaTrackingConfig` too); the sensor-aware defaults are applied
        (:meth:`TrackingDiagramConfig.resolved`).
    meshcat : Meshcat, optional
        If given, a SceneGraph and a MeshcatVisualizer are added (the model's visual geometry is drawn).

    Returns
    -------
    TrackingDiagram
        The Diagram and its named parts. Use :meth:`TrackingDiagram.set_initial_state` on a fresh root context.

    Raises
    ------
    ValueError
        If the model is not fully actuated, its size differs from the trajectory's, or a payload frame, a GP file
        (:class:`~fl_drake.learning.GPFileError`) or a disturbance does not fit it.
    """
    v.instance("build_tracking_diagram", "config", config, TrackingDiagramConfig)
    config = config.resolved()
    o, tc, d = type(config).__name__, config.period_s, config.disturbances
    builder = DiagramBuilder()
    plant = MultibodyPlant(tc)
    plant.set_name("plant")
    scene_graph = None
    if meshcat is not None:
        scene_graph = builder.AddNamedSystem("scene_graph", SceneGraph())
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    instance = config.add_model(plant)
    add_rotor_actuators(plant, d)
    plant.Finalize()
    apply_rotor_inertia(plant, d)
    n = plant.num_velocities()
    if plant.num_positions() != n or plant.num_actuated_dofs() != n:
        raise v.fail(o, "model", "a fully actuated model with nq == nv == number of actuators",
                     f"nq={plant.num_positions()}, nv={n}, actuators={plant.num_actuated_dofs()}")
    if config.trajectory.num_joints != n:
        raise v.fail(o, "trajectory", f"{n} joints (the model's)", f"{config.trajectory.num_joints} joints")
    if config.payload is not None:
        config.payload.spatial_inertia(plant)  # the frame exists
    nominal = MultibodyPlant(0.0)
    config.add_model(nominal)
    nominal.Finalize()
    nominal_context = nominal.CreateDefaultContext()
    perturbation = None
    if config.controller != Controller.ORACLE:
        perturbation = perturb_inertial_parameters(nominal, nominal_context, config.mismatch, config.seed,
                                                   distribution=config.distribution)
    nominal.SetPositions(nominal_context, np.asarray(config.trajectory.center))  # q_0 of the PD / adaptive K_D
    metadata = residual_gp_metadata(config.robot_name(plant, instance), nominal, config.learning.acceleration_input,
                                    tc)
    gp = None
    if config.controller == Controller.LEARNED:
        gp = (load_residual_gp(config.initial_gp, metadata) if config.initial_gp is not None else
              residual_gp_for_task(config.trajectory, nominal, nominal_context, config.mismatch, config.learning))

    builder.AddSystem(plant)
    trajectory = builder.AddNamedSystem("trajectory", SinusoidalTrajectorySource(config.trajectory))
    velocity = config.sensing.controller_velocity_weights(  # the controllers' q̇; None: the backward difference
        tc, config.velocity_scale, friction=config.friction_parameters() is not None)
    if gp is not None:  # the estimator and the residual target fused (one Python update per tick)
        target_config = ResidualTargetConfig.for_estimator(config.estimator, tc, config.learning,
                                                           config.sensing.delay_steps(tc))
        estimator_system = TorqueResidualSampler(nominal, nominal_context, config.estimator, target_config,
                                                 velocity, packed_applied=True)
    else:
        estimator_system = FiniteDifferenceEstimator(n, config.estimator, period_s=tc, velocity_weights=velocity)
    encoder, estimator, estimate = add_sensing(builder, config, plant, estimator_system)
    controller = add_controller(builder, config, nominal, nominal_context)
    builder.Connect(estimate, controller.GetInputPort("estimated_state"))
    builder.Connect(trajectory.get_desired_state_output_port(), controller.GetInputPort("desired_state"))
    actuation = add_actuation_disturbances(builder, controller.GetOutputPort("actuation"), plant, d, tc)
    builder.Connect(actuation, plant.get_actuation_input_port())
    if scene_graph is not None:
        builder.Connect(plant.get_geometry_pose_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
        builder.Connect(scene_graph.get_query_output_port(), plant.get_geometry_query_input_port())
    friction = config.friction_parameters()
    extra = None
    if friction is not None:
        system = builder.AddNamedSystem("friction", JointFriction(n, friction))
        builder.Connect(plant.get_state_output_port(), system.get_plant_state_input_port())
        extra = system.get_generalized_force_output_port()
    force = add_generalized_force_disturbances(builder, plant, d, extra)
    if force is not None:
        builder.Connect(force, plant.get_applied_generalized_force_input_port())

    zeros = builder.AddNamedSystem("zeros", ConstantVectorSource(np.zeros(n)))
    u_port = zeros.get_output_port()
    correction = zeros.get_output_port()
    target = learner = None
    if config.controller in FL_LAWS:
        u_port = controller.GetOutputPort("commanded_acceleration")
    if gp is not None:
        target = estimator
        learner = builder.AddNamedSystem("learner", GaussianProcessResidualLearner(
            gp, ResidualLearnerConfig(period_s=tc, packed_input=True)))
        applied = builder.AddNamedSystem("applied_signals", Multiplexer([2 * n, n, n, n]))
        for i, port in enumerate((estimate, u_port, learner.get_prediction_output_port(),
                                  controller.GetOutputPort("requested_force"))):
            builder.Connect(port, applied.get_input_port(i))
        builder.Connect(applied.get_output_port(0), target.get_applied_input_port())
        sample = builder.AddNamedSystem("learning_sample", Multiplexer([4 * n + 1, 2 * n, n]))  # [X, Y, valid, query]
        for i, port in enumerate((target.get_training_pair_output_port(), estimate, u_port)):
            builder.Connect(port, sample.get_input_port(i))
        builder.Connect(sample.get_output_port(0), learner.get_learning_sample_input_port())
        correction = learner.get_prediction_output_port()
    elif config.controller == Controller.ORACLE and config.payload is not None:
        after = nominal_context.Clone()
        config.payload.attach(nominal, after)
        oracle = builder.AddNamedSystem("payload_knowledge", ModelChangeCorrection(
            nominal, nominal_context, after, config.payload.attach_at_s, tc))
        builder.Connect(estimate, oracle.get_estimated_state_input_port())
        builder.Connect(u_port, oracle.get_commanded_acceleration_input_port())
        correction = oracle.get_correction_output_port()
    if config.controller in FL_LAWS:
        builder.Connect(correction, controller.GetInputPort("correction"))

    period = tc if config.log_period_s is None else config.log_period_s
    signals = {"state": plant.get_state_output_port(), "desired": trajectory.get_desired_state_output_port(),
               "torque": controller.GetOutputPort("generalized_force"), "correction": correction,
               "commanded_acceleration": u_port}
    logger, layout = add_logger(builder, "log", signals, period)
    training_logger = None
    if config.log_training and target is not None:
        training_logger, _ = add_logger(builder, "log_training", {
            name: target.GetOutputPort(name) for name in ("training_input", "training_target", "training_valid")},
            period)
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(controller.GetOutputPort("actuation"), "actuation")
    builder.ExportOutput(trajectory.get_desired_state_output_port(), "desired_state")
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("tracking")
    q0, v0, _ = config.trajectory.evaluate(0.0)
    return TrackingDiagram(
        diagram=diagram, plant=plant, instance=instance, nominal_plant=nominal, nominal_context=nominal_context,
        controller=controller, encoder=encoder, estimator=estimator, trajectory=trajectory, target=target,
        learner=learner, logger=logger, log_layout=layout, training_logger=training_logger,
        perturbation=perturbation, initial_state=np.concatenate((q0, v0)),
        end_effector_frame=config.end_effector(plant, instance), gp_metadata=metadata, scene_graph=scene_graph,
        config=config,
    )
