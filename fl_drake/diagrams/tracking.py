"""The tracking simulation: the true plant and its world, joined to the plant-free controller by two ports.

:func:`build_tracking_diagram` composes, and only composes::

    ┌──────────────────────────── world ─────────────────────────────┐      ┌──────── controller ────────┐
    true plant ─state─▶ encoder ─▶ [delay, position noise] ─────────────┼─ measured_position ─▶ (build_iiwa_  │
    (MultibodyPlant at plant_time_step_s; friction, payload, scaling)    │                     controller)   │
      ▲                                                                  │                                   │
      └── actuation ◀─ [ZOH if continuous] ◀─ [torque response, noise] ◀┼────────────── torque ◀────────────┘

The controller Diagram (:func:`~fl_drake.controller.build_iiwa_controller`) holds the reference, the estimator, the
sample pairing, the GP learner and the FL law; the world holds the true plant (``plant``), its sensing
(``encoder``: a C++ ``MatrixGain`` selecting q when the sensor is ideal, else a
:class:`~fl_drake.world.JointEncoder`), the unmodeled friction (``friction``) and the disturbance stages
(:mod:`fl_drake.diagrams.disturbances`). The two meet at ``measured_position`` and ``torque`` only (the velocity
noise of a robustness test, which perturbs what the controller believes, enters at the controller's
``estimate_perturbation``). The timing is the controller's contract (:mod:`fl_drake.controller.controller_diagram`):
the torque on ``[t_k, t_{k+1})`` comes from the measurements up to ``t_k``; the builder adds no compensation. The
world may step finer than the controller (``plant_time_step_s``, a whole divisor of the period) or be continuous
(``plant_time_step_s = 0``: the torque reaches the plant through a ``ZeroOrderHold``, the world's D/A converter).
One logger (``log``) records the plant state and the controller's outputs of every tick.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import Context, Diagram, DiagramBuilder, OutputPort, System
from pydrake.systems.primitives import MatrixGain, VectorLogSink, ZeroOrderHold

from fl_drake import _validation as v
from fl_drake.controller.feedback_linearization import actuation_permutation
from fl_drake.controller.iiwa_controller import IiwaController, build_iiwa_controller
from fl_drake.diagrams._tracking_stages import add_logger, add_sensing, velocity_perturbation
from fl_drake.diagrams.disturbances import add_actuation_disturbances, add_generalized_force_disturbances
from fl_drake.diagrams.tracking_config import TrackingDiagramConfig
from fl_drake.learning import OnlineGaussianProcess
from fl_drake.perturbation import ParameterPerturbation
from fl_drake.world.joint_friction import JointFriction
from fl_drake.world.plant_disturbances import add_rotor_actuators, apply_body_scaling, apply_rotor_inertia

__all__ = ["TrackingDiagram", "TrackingDiagramConfig", "build_tracking_diagram"]


@dataclass(frozen=True)
class TrackingDiagram:
    """The built simulation and handles to its parts (see :func:`build_tracking_diagram`).

    Attributes
    ----------
    diagram : Diagram
        The complete system, named ``"tracking"``; exported outputs ``plant_state`` (2n), ``torque`` (n, the
        controller's output) and ``desired_state`` (3n).
    plant : MultibodyPlant
        The simulated (true) plant, ``time_step = plant_time_step_s`` (0: continuous).
    instance : ModelInstanceIndex
        The robot's model instance in ``plant``.
    controller : IiwaController
        The plant-free controller (its Diagram is the subsystem ``"controller"``).
    encoder : System
        ``"encoder"``, the world's position sensor.
    logger : VectorLogSink
        ``log``: one logger of the multiplexed signals of :attr:`log_layout`.
    log_layout : Mapping[str, slice]
        Rows of the logger: ``state`` (2n: plant q, v), ``desired`` (3n), ``torque`` (n, generalized order,
        clipped), ``correction`` (n: ε applied), ``commanded_acceleration`` (n; zero for adaptive and drake_idc);
        with ``log_training`` also ``training_pair`` (X 3n, Y n, valid 1).
    initial_state : numpy.ndarray
        ``(2n,)`` plant state at t = 0: the trajectory's initial point (at rest).
    end_effector_frame : str
        The frame whose path the experiments report.
    scene_graph : SceneGraph or None
        Present when a Meshcat was given.
    config : TrackingDiagramConfig
        The resolved configuration used.
    """

    diagram: Diagram
    plant: MultibodyPlant
    instance: ModelInstanceIndex
    controller: IiwaController
    encoder: System
    logger: VectorLogSink
    log_layout: Mapping[str, slice]
    initial_state: np.ndarray
    end_effector_frame: str
    scene_graph: SceneGraph | None
    config: TrackingDiagramConfig

    @property
    def nominal_plant(self) -> MultibodyPlant:
        """The controller's model (continuous, not in the Diagram)."""
        return self.controller.nominal_plant

    @property
    def nominal_context(self) -> Context:
        """The context of :attr:`nominal_plant` holding the nominal parameters."""
        return self.controller.nominal_context

    @property
    def perturbation(self) -> ParameterPerturbation | None:
        """True vs nominal parameters (None for the oracle)."""
        return self.controller.perturbation

    @property
    def gp_metadata(self) -> dict:
        """What the learner's GP is for (:func:`~fl_drake.residual.residual_gp_metadata`)."""
        return self.controller.gp_metadata

    @property
    def estimator(self) -> System:
        """The controller's ``estimator``."""
        return self.controller.systems["estimator"]

    @property
    def learner(self) -> System | None:
        """The controller's ``learner`` (learned controller only)."""
        return self.controller.systems.get("learner")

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
        over ``k → k+1``; with ``log_training``, ``training_input`` (3n), ``training_target`` (n) and
        ``training_valid`` of the pair the learner adds at ``t_k`` (of step ``k − lag``; the last row is invalid:
        the logger samples a tick before its updates, so that pair is row k + 1 of the raw log).

        Parameters
        ----------
        context : Context
            The root context the simulation ran in.
        """
        log = self.logger.FindLog(context)
        data = log.data().T
        out = {"t": log.sample_times().copy()}
        for name, rows in self.log_layout.items():
            if name != "training_pair":
                out[name] = data[:, rows].copy()
        if "training_pair" in self.log_layout:
            pair = np.zeros_like(data[:, self.log_layout["training_pair"]])
            pair[:-1] = data[1:, self.log_layout["training_pair"]]
            n = self.plant.num_velocities()
            out["training_input"], out["training_target"] = pair[:, :3 * n], pair[:, 3 * n:4 * n]
            out["training_valid"] = pair[:, 4 * n]
        return out

    def gp(self, context: Context) -> OnlineGaussianProcess | None:
        """The learner's live GP in a root context (None without a learner); ``.copy()`` it to keep a snapshot.

        Parameters
        ----------
        context : Context
            A root context of :attr:`diagram`.
        """
        return self.controller.gp(context)


def _actuation(builder: DiagramBuilder, torque: OutputPort, plant: MultibodyPlant) -> OutputPort:
    """The controller's generalized torque in the plant's actuator order (a C++ permutation when it differs)."""
    permutation = actuation_permutation(plant)
    if np.array_equal(permutation, np.eye(permutation.shape[0])):
        return torque
    gain = builder.AddNamedSystem("to_actuators", MatrixGain(permutation))
    builder.Connect(torque, gain.get_input_port())
    return gain.get_output_port()


def build_tracking_diagram(config: TrackingDiagramConfig, meshcat: Meshcat | None = None) -> TrackingDiagram:
    """The true plant and its world composed with the plant-free controller of ``config`` (module docstring).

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
    tc, d = config.period_s, config.disturbances
    noisy_velocity = bool(np.any(np.asarray(d.velocity_noise_std, dtype=float) > 0.0))
    controller = build_iiwa_controller(config, estimate_perturbation=noisy_velocity)
    builder = DiagramBuilder()
    plant = MultibodyPlant(config.plant_time_step)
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
    if controller.num_positions != n:
        raise v.fail(type(config).__name__, "model", f"a true plant of the controller's {controller.num_positions} "
                     "joints", f"{n} joints")
    if config.payload is not None:
        config.payload.spatial_inertia(plant)  # the frame exists
    builder.AddSystem(plant)
    builder.AddNamedSystem("controller", controller.diagram)
    encoder, measured = add_sensing(builder, config, plant)
    builder.Connect(measured, controller.get_measured_position_input_port())
    if noisy_velocity:
        builder.Connect(velocity_perturbation(builder, d, n, tc),
                        controller.diagram.GetInputPort("estimate_perturbation"))
    torque = controller.get_torque_output_port()
    actuation = add_actuation_disturbances(builder, _actuation(builder, torque, plant), plant, d, tc)
    if config.plant_time_step == 0.0:  # the world's D/A converter: τ_k over the closed step
        hold = builder.AddNamedSystem("torque_hold", ZeroOrderHold(tc, actuation.size()))
        builder.Connect(actuation, hold.get_input_port())
        actuation = hold.get_output_port()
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

    period = tc if config.log_period_s is None else config.log_period_s
    signals = {"state": plant.get_state_output_port(), "desired": controller.get_output_port("desired_state"),
               "torque": torque, "correction": controller.get_output_port("correction"),
               "commanded_acceleration": controller.get_output_port("commanded_acceleration")}
    if config.log_training and controller.learners:
        signals["training_pair"] = controller.get_output_port("training_pair")
    logger, layout = add_logger(builder, "log", signals, period)
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(torque, "torque")
    builder.ExportOutput(controller.get_output_port("desired_state"), "desired_state")
    if meshcat is not None:
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("tracking")
    q0, v0, _ = config.trajectory.evaluate(0.0)
    return TrackingDiagram(
        diagram=diagram, plant=plant, instance=instance, controller=controller, encoder=encoder, logger=logger,
        log_layout=layout, initial_state=np.concatenate((q0, v0)),
        end_effector_frame=config.end_effector(plant, instance), scene_graph=scene_graph, config=config,
    )
