"""One Pendubot (or acrobot) swing-up trial: the true plant and its world, joined to the plant-free controller.

:func:`build_swingup_diagram` takes one picklable :class:`SwingUpTrialConfig` (as
:func:`~fl_drake.diagrams.build_tracking_diagram` takes its config) and composes, and only composes::

    ┌──────────────────────────── world ─────────────────────────────┐      ┌──────── controller ────────┐
    true plant ─state─▶ encoder ─▶ [delay, position noise] ─────────────┼─ measured_position ─▶ (build_pendubot_│
    (the true parameters, scaled; rotor inertia; friction, pulses)      │                       controller)  │
      ▲                                                                 │                                    │
      └── actuation ◀─ [ZOH if continuous] ◀─ [torque response, noise] ◀┼────── torque (τ_a, 0) ◀────────────┘

The controller (:func:`~fl_drake.controller.build_pendubot_controller`: estimator, plan stabilizer (TVLQR, then the
balancing LQR), collocated PFL, ε_a pairing and learner) follows the contract of
:mod:`fl_drake.controller.controller_diagram`: the torque on ``[t_k, t_{k+1})`` comes from the measurements up to
``t_k``; its ε_a pairs the a-posteriori sample of step ``k − lag`` with the actuation it commanded over that step (a
torque disturbance after it is part of what ε_a must learn). The bracketed stages are the
:class:`~fl_drake.Disturbances` of the trial (:mod:`fl_drake.diagrams.disturbances`): conditions the controller is not
told about; velocity noise perturbs what the controller believes and enters at its ``estimate_perturbation``.

The controller's nominal plant is built from ``nominal_parameters`` (a continuous plant outside the Diagram); the true
plant from ``true_parameters`` scaled by ``Disturbances.plant_scaling``, with the reflected rotor inertia of
``Disturbances.rotor_inertia``, stepping at ``plant_time_step_s``.

Friction (``docs/friction.md``): the true plant's joint damping ``true_parameters.b1, b2`` (Drake joint damping),
plus ``Disturbances.damping`` / ``coulomb_friction`` by the one law; the controller knows ``nominal_parameters.b1,
b2`` and nothing of the disturbances.

What a trial re-learns (:attr:`SwingUpTrialConfig.relearns`): only ε_a, online, and only with ``learn_online`` and an
``actuated_gp``. ε_u and the plan are not in the trial: ``schedule`` was planned with the ε_u of the loop that made
it and stays as it is. So a replay of a saved policy on another plant (:func:`~fl_drake.experiments.run_policy_trial`,
the robustness variants ``"online"`` / ``"frozen"``) never re-learns ε_u or re-plans; only the ``"relearn"`` variant,
the whole learning loop on the perturbed plant, does.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from pydrake.geometry import Meshcat, MeshcatVisualizer, SceneGraph
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Diagram, DiagramBuilder, System
from pydrake.systems.primitives import MatrixGain, VectorLogSink, ZeroOrderHold

from fl_drake import _validation as v
from fl_drake.config.disturbances import Disturbances
from fl_drake.controller.controller_diagram import ControllerDiagram
from fl_drake.controller.pendubot_controller import build_pendubot_controller, nominal_pendubot_plant
from fl_drake.diagrams._tracking_stages import velocity_perturbation
from fl_drake.diagrams.disturbances import (
    add_actuation_disturbances,
    add_generalized_force_disturbances,
    add_measurement_disturbances,
)
from fl_drake.experiments.pendubot_settings import TrialSettings
from fl_drake.learning import OnlineGaussianProcess
from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.planning.stabilization import FeedbackSchedule
from fl_drake.planning.swingup_library import SwingUpLibrary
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
        The simulated Pendubot or acrobot (before ``disturbances.plant_scaling``; its actuator on the joint
        ``actuated_joint``, ``torque_limit`` that joint's).
    nominal_parameters : PendubotParameters
        The controller's model (e.g. perturbed by the mismatch).
    schedule : FeedbackSchedule
        The plan and its gains as arrays (:func:`fl_drake.planning.swing_up_feedback`).
    settings : TrialSettings
        Period, stated sensor, estimator, ε_a training-pair choices (``acceleration_input``, ``state_source``,
        ``skip_saturated``); stored resolved (:meth:`~fl_drake.experiments.pendubot_settings.TrialSettings.resolved`:
        the estimator None → the sensor-aware rule).
    actuated_gp : OnlineGaussianProcess or None
        Initial ε_a GP, input (q, q̇, q̈_a or u) (5,), output (1,) [N·m]; None = no ε_a (a zero residual).
    learn_online : bool
        Whether the ε_a learner adds samples during the trial (False = prediction from ``actuated_gp`` only).
    plant_time_step_s : float or None
        Time step of the simulated true plant [s]: None = the control period; a whole divisor of it; 0 = a
        continuous plant (the torque reaches it through a ``ZeroOrderHold``).
    disturbances : Disturbances
        Conditions the controller is not told about.
    seed : int
        Seed of the encoder's noise (>= 0); the disturbances carry their own.
    actuated_joint : int
        The robot of both plants (the true one and the controller's): 0 = the shoulder carries the torque (the
        Pendubot, default), 1 = the elbow (the acrobot).
    library : SwingUpLibrary or None
        Swing-ups planned ahead from many start states (:func:`~fl_drake.experiments.build_swingup_library`): the
        controller's stabilizer is then the any-start :class:`~fl_drake.controller.LibraryStabilizer` (it enters
        a plan that passes near and re-enters another when the robot leaves its plan); None (default): the
        :class:`~fl_drake.controller.TrajectoryStabilizer` of ``schedule`` alone.
    """

    true_parameters: PendubotParameters
    nominal_parameters: PendubotParameters
    schedule: FeedbackSchedule
    settings: TrialSettings = field(default_factory=TrialSettings)
    actuated_gp: OnlineGaussianProcess | None = None
    learn_online: bool = True
    plant_time_step_s: float | None = None
    disturbances: Disturbances = field(default_factory=Disturbances)
    seed: int = 0
    actuated_joint: int = 0
    library: SwingUpLibrary | None = None

    def __post_init__(self) -> None:
        o = type(self).__name__
        object.__setattr__(self, "actuated_joint", v.integer(o, "actuated_joint", self.actuated_joint, 0, 1))
        v.instance(o, "true_parameters", self.true_parameters, PendubotParameters)
        v.instance(o, "nominal_parameters", self.nominal_parameters, PendubotParameters)
        v.instance(o, "schedule", self.schedule, FeedbackSchedule)
        v.instance(o, "settings", self.settings, TrialSettings)
        object.__setattr__(self, "settings", self.settings.trial_settings.resolved())
        v.instance(o, "actuated_gp", self.actuated_gp, OnlineGaussianProcess, optional=True)
        if self.actuated_gp is not None and (self.actuated_gp.input_dim, self.actuated_gp.output_dim) != (5, 1):
            raise v.fail(o, "actuated_gp", "a GP with input_dim 5 and output_dim 1", self.actuated_gp)
        object.__setattr__(self, "learn_online", v.boolean(o, "learn_online", self.learn_online))
        object.__setattr__(self, "plant_time_step_s", v.plant_time_step(o, "plant_time_step_s", self.plant_time_step_s,
                                                                        self.period_s))
        v.instance(o, "disturbances", self.disturbances, Disturbances)
        object.__setattr__(self, "seed", v.integer(o, "seed", self.seed, 0))
        self.disturbances.delay_steps(self.period_s)
        v.instance(o, "library", self.library, SwingUpLibrary, optional=True)

    # What build_swingup_diagram reads of the settings.
    period_s = property(lambda self: self.settings.period_s, doc="Control and plant period Tc [s] (``settings``).")
    sensing = property(lambda self: self.settings.sensing, doc="The stated sensor (``settings``).")
    estimator = property(lambda self: self.settings.estimator, doc="The resolved estimator (``settings``).")
    actuated = property(lambda self: self.settings.actuated, doc="ε_a training-pair settings (``settings``).")

    @property
    def relearns(self) -> Mapping[str, bool]:
        """What this trial learns while it runs: ``{"eps_a": learn_online and actuated_gp is not None, "eps_u":
        False, "plan": False}``.

        ε_a (the actuated residual [N·m]) is learned online from the trial's own samples when ``learn_online`` and
        an ``actuated_gp`` are given (frozen, prediction only, when ``learn_online`` is False). ε_u (the passive
        residual) and the plan are never re-learned in a trial: the ``schedule`` is fixed. A replay of a saved
        policy (:meth:`~fl_drake.experiments.SwingUpPolicy.trial_config`) therefore re-learns ε_a at most.
        """
        return {"eps_a": bool(self.learn_online and self.actuated_gp is not None), "eps_u": False, "plan": False}

    @property
    def plant_time_step(self) -> float:
        """The true plant's time step [s]: ``plant_time_step_s``, or the period when it is None (0: continuous)."""
        return self.period_s if self.plant_time_step_s is None else self.plant_time_step_s

    @property
    def discrete_plant(self) -> bool:
        """Whether the true plant is a discrete plant stepping at the period (then ε_a pairs each sample with its own
        step's torque; see :func:`~fl_drake.controller.build_pendubot_controller`)."""
        return abs(self.plant_time_step - self.period_s) <= 1e-12 * self.period_s


@dataclass(frozen=True)
class SwingUpDiagram:
    """The built trial and handles to its parts.

    Attributes
    ----------
    diagram : Diagram
        The whole trial, named ``"swingup"``; exported outputs ``plant_state`` (4,), ``torque`` (2,) [N·m] (the
        controller's saturated command, passive entry 0) and ``reference_state`` (4,).
    plant : MultibodyPlant
        The true (simulated) plant, ``"plant"``.
    controller : ControllerDiagram
        The plant-free controller (the subsystem ``"controller"``).
    encoder : JointEncoder
        ``"encoder"``, the world's position sensor.
    loggers : Mapping[str, VectorLogSink]
        At Tc: ``"state"`` (4, true plant), ``"measured"`` (2, what the controller receives), ``"torque"`` (1, the
        commanded saturated actuation), ``"residual"`` (1, ε_a acting), ``"command"`` (1, u), ``"reference"`` (4),
        ``"saturated"`` (1).
    scene_graph : SceneGraph or None
        Present when a Meshcat was given.
    config : SwingUpTrialConfig
        The configuration used.
    """

    diagram: Diagram
    plant: MultibodyPlant
    controller: ControllerDiagram
    encoder: JointEncoder
    loggers: Mapping[str, VectorLogSink]
    scene_graph: SceneGraph | None
    config: SwingUpTrialConfig

    nominal_plant = property(lambda self: self.controller.nominal_plant, doc="The controller's nominal plant.")
    nominal_context = property(lambda self: self.controller.nominal_context, doc="Its context (nominal parameters).")

    @property
    def stabilizer(self) -> System:
        """The controller's ``stabilizer``."""
        return self.controller.systems["stabilizer"]

    @property
    def estimator(self) -> System:
        """The controller's ``estimator``."""
        return self.controller.systems["estimator"]

    @property
    def target(self) -> System | None:
        """The controller's ε_a ``pairing`` (None without ε_a)."""
        return self.controller.systems.get("pairing")

    @property
    def learner(self) -> System | None:
        """The controller's ε_a ``learner`` (None without ε_a)."""
        return self.controller.systems.get("learner")


def _named(builder: DiagramBuilder, system, name: str):
    builder.AddSystem(system)
    system.set_name(name)
    return system


def _true_plant(builder: DiagramBuilder, config: SwingUpTrialConfig, scene_graph: SceneGraph | None
                ) -> MultibodyPlant:
    d = config.disturbances
    plant = MultibodyPlant(config.plant_time_step)
    plant.set_name("plant")
    if scene_graph is not None:
        plant.RegisterAsSourceForSceneGraph(scene_graph)
    add_pendubot(plant, scaled_pendubot_parameters(config.true_parameters, d.plant_scaling.pendubot),
                 actuated_joint=config.actuated_joint)
    add_rotor_actuators(plant, d)
    plant.Finalize()
    apply_rotor_inertia(plant, d)
    builder.AddSystem(plant)
    return plant


def build_swingup_diagram(config: SwingUpTrialConfig, meshcat: Meshcat | None = None) -> SwingUpDiagram:
    """Build one swing-up trial: world + plant-free controller (see the module docstring).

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
    noisy_velocity = bool(np.any(np.asarray(d.velocity_noise_std, dtype=float) > 0.0))
    controller = build_pendubot_controller(config, config.learn_online, estimate_perturbation=noisy_velocity,
                                           discrete_plant=config.discrete_plant)
    builder = DiagramBuilder()
    scene_graph = _named(builder, SceneGraph(), "scene_graph") if meshcat is not None else None
    plant = _true_plant(builder, config, scene_graph)
    builder.AddNamedSystem("controller", controller.diagram)
    encoder = _named(builder, JointEncoder(2, config.sensing, period_s=tc, seed=config.seed), "encoder")
    builder.Connect(plant.get_state_output_port(), encoder.get_plant_state_input_port())
    measured = add_measurement_disturbances(builder, encoder.get_measured_position_output_port(), d, tc)
    builder.Connect(measured, controller.get_measured_position_input_port())
    if noisy_velocity:
        builder.Connect(velocity_perturbation(builder, d, 2, tc),
                        controller.diagram.GetInputPort("estimate_perturbation"))
    torque = controller.get_torque_output_port()
    to_actuators = _named(builder, MatrixGain(controller.nominal_plant.MakeActuationMatrix().T), "to_actuators")
    builder.Connect(torque, to_actuators.get_input_port())
    commanded = to_actuators.get_output_port()
    actuation = add_actuation_disturbances(builder, commanded, plant, d, tc,
                                           torque_limits=(config.true_parameters.torque_limit,))
    if config.plant_time_step == 0.0:  # the world's D/A converter: τ_k over the closed step
        hold = _named(builder, ZeroOrderHold(tc, actuation.size()), "torque_hold")
        builder.Connect(actuation, hold.get_input_port())
        actuation = hold.get_output_port()
    builder.Connect(actuation, plant.get_actuation_input_port())
    force = add_generalized_force_disturbances(builder, plant, d)
    if force is not None:
        builder.Connect(force, plant.get_applied_generalized_force_input_port())
    logged = {"state": plant.get_state_output_port(), "measured": measured, "torque": commanded,
              "residual": controller.get_output_port("correction"),
              "command": controller.get_output_port("commanded_acceleration"),
              "reference": controller.get_output_port("desired_state"),
              "saturated": controller.get_output_port("saturated")}
    loggers = {}
    for name, port in logged.items():
        sink = _named(builder, VectorLogSink(port.size(), tc), f"log_{name}")
        builder.Connect(port, sink.get_input_port())
        loggers[name] = sink
    builder.ExportOutput(plant.get_state_output_port(), "plant_state")
    builder.ExportOutput(torque, "torque")
    builder.ExportOutput(controller.get_output_port("desired_state"), "reference_state")
    if scene_graph is not None:
        builder.Connect(plant.get_geometry_pose_output_port(), scene_graph.get_source_pose_port(plant.get_source_id()))
        builder.Connect(scene_graph.get_query_output_port(), plant.get_geometry_query_input_port())
        MeshcatVisualizer.AddToBuilder(builder, scene_graph, meshcat)
    diagram = builder.Build()
    diagram.set_name("swingup")
    return SwingUpDiagram(diagram=diagram, plant=plant, controller=controller, encoder=encoder, loggers=loggers,
                          scene_graph=scene_graph, config=config)
