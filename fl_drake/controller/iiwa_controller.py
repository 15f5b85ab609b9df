"""The fully actuated robot's plant-free controller: :func:`build_tracking_controller` (any model file or builder),
:func:`build_iiwa_controller` (the iiwa 7 preset).

One Diagram, ``measured_position`` → ``torque`` (the contract: :mod:`fl_drake.controller.controller_diagram`)::

    measured_position ─▶ estimator ─(q̂, q̂̇)_k─▶ [+ estimate_perturbation] ─▶ law ─ τ_k = M̂u_k + n̂ + ε_k ─▶ torque
                             │ sample (q, q̇, q̈)_{k−lag}                        ▲ ε_k  │ u_k, τ requested
                             ▼                                                 │      ▼
                          pairing ◀── applied (q̂, q̂̇, u, ε, τ requested)_k ─────┼──────┘
                             │ training_pair [X, Y, valid] of step k − lag      │
                             ▼                                                 │
                          learner (GP) ◀── query (q̂_k, q̂̇_k, u_k) ───────────────┘
    trajectory (sampled at t_k) ─(q_d, q̇_d, q̈_d)_k─▶ law

Systems (named): ``trajectory`` (:class:`~fl_drake.controller.SinusoidalTrajectory`, sampled at the ticks),
``estimator`` (:class:`~fl_drake.residual.FiniteDifferenceEstimator`), ``law``
(:class:`~fl_drake.controller.FeedbackLinearizationLaw`; for ``"adaptive"`` the Slotine–Li controller, for
``"drake_idc"`` Drake's C++ ``InverseDynamicsController``), and for ``"learned"`` ``pairing``
(:class:`~fl_drake.residual.TorqueResidualTarget`) and ``learner``
(:class:`~fl_drake.residual.GaussianProcessResidualLearner`); for ``"oracle"`` with a payload,
``payload_knowledge`` (:class:`~fl_drake.controller.ModelChangeCorrection`). The multiplexers ``applied`` and
``query`` are Drake's C++ ``Multiplexer``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import DiagramBuilder, OutputPort
from pydrake.systems.primitives import Adder, ConstantVectorSource, Multiplexer

from fl_drake import _validation as v
from fl_drake.choices import Controller, ControlMode
from fl_drake.controller.adaptive_computed_torque import AdaptiveComputedTorqueController
from fl_drake.controller.controller_diagram import ControllerDiagram
from fl_drake.controller.drake_idc import make_drake_idc
from fl_drake.controller.fl_law import FeedbackLinearizationLaw
from fl_drake.controller.model_change_correction import ModelChangeCorrection
from fl_drake.controller.trajectory_source import SinusoidalTrajectory
from fl_drake.learning import GPFileError
from fl_drake.perturbation import ParameterPerturbation, inertial_difference, perturb_inertial_parameters
from fl_drake.residual._pairing import unsmoothed
from fl_drake.residual.finite_difference import FiniteDifferenceEstimator
from fl_drake.residual.gp_residual_learner import GaussianProcessResidualLearner
from fl_drake.residual.residual_gp import load_residual_gp, residual_gp_for_task, residual_gp_metadata
from fl_drake.residual.residual_targets import TorqueResidualTarget
from fl_drake.residual.torque_pairing import TorquePairingConfig

__all__ = ["FL_LAWS", "IiwaController", "build_iiwa_controller", "build_tracking_controller", "nominal_model"]

FL_LAWS = (Controller.NOMINAL, Controller.LEARNED, Controller.ORACLE, Controller.PD)
"""The controllers built as a :class:`~fl_drake.controller.FeedbackLinearizationLaw` (with a correction input)."""


@dataclass(frozen=True)
class IiwaController(ControllerDiagram):
    """:class:`~fl_drake.controller.ControllerDiagram` of a fully actuated robot, with its nominal model's story.

    Attributes
    ----------
    perturbation : ParameterPerturbation or None
        True vs nominal parameters (None for the oracle).
    gp_metadata : dict
        What the learner's GP is for (:func:`~fl_drake.residual.residual_gp_metadata`).
    config : TrackingDiagramConfig or None
        The resolved configuration used.

    Other Parameters
    ----------------
    diagram, period_s, nominal_plant, nominal_context, learners, systems, extra_inputs
        As :class:`~fl_drake.controller.ControllerDiagram`.
    """

    perturbation: ParameterPerturbation | None = None
    gp_metadata: dict = field(default_factory=dict)
    config: object = None


def nominal_model(config: object) -> tuple[MultibodyPlant, object, object, ParameterPerturbation | None]:
    """The controller's continuous model of ``config``'s robot and its context with the nominal parameters.

    Parameters
    ----------
    config : TrackingDiagramConfig
        Model (``add_model``), ``controller`` (the oracle keeps the true parameters), and the nominal model:
        ``nominal_model_path`` (the user's own model of the same joints), else the true model perturbed by
        ``mismatch``, ``seed``, ``distribution``.

    Returns
    -------
    tuple
        ``(plant, context, model_instance, perturbation)``; the context's positions are the trajectory's centre
        (the ``q_0`` of the PD law's and the adaptive law's constant inertia). With ``nominal_model_path`` the
        perturbation is the real difference of the two models (:func:`~fl_drake.perturbation.inertial_difference`).

    Raises
    ------
    ValueError
        If the model is not fully actuated, its size differs from the trajectory's, or the nominal model's joints
        differ from the robot's (both named).
    """
    own = config.nominal_model_path is not None and config.controller != Controller.ORACLE
    nominal = MultibodyPlant(0.0)
    instance = (config.add_nominal_model if own else config.add_model)(nominal)
    nominal.Finalize()
    context = nominal.CreateDefaultContext()
    perturbation, robot, robot_instance = None, nominal, instance
    if own:
        robot = true_plant = MultibodyPlant(0.0)
        robot_instance = config.add_model(true_plant)
        true_plant.Finalize()
        joints, model = _moving_joints(true_plant, robot_instance), _moving_joints(nominal, instance)
        if joints != model or true_plant.num_positions() != nominal.num_positions():
            raise v.fail(type(config).__name__, "nominal_model_path",
                         f"a model of the robot's {len(joints)} joints ({', '.join(joints)})",
                         f"{config.nominal_model_path} with {len(model)} joints ({', '.join(model)})")
        perturbation = inertial_difference(true_plant, true_plant.CreateDefaultContext(), nominal, context)
    elif config.controller != Controller.ORACLE:
        perturbation = perturb_inertial_parameters(nominal, context, config.mismatch, config.seed,
                                                   distribution=config.distribution)
    _check_scaled_bodies(config, robot, robot_instance)
    n = nominal.num_velocities()
    if nominal.num_positions() != n or nominal.num_actuated_dofs() != n:
        raise v.fail(type(config).__name__, "model", "a fully actuated model with nq == nv == number of actuators",
                     f"nq={nominal.num_positions()}, nv={n}, actuators={nominal.num_actuated_dofs()}")
    if config.trajectory.num_joints != n:
        raise v.fail(type(config).__name__, "trajectory", f"{n} joints (the model's)",
                     f"{config.trajectory.num_joints} joints")
    friction = config.friction_parameters()
    if friction is not None and friction.num_velocities != n:
        raise v.fail(type(config).__name__, "friction", f"FrictionParameters for the model's {n} joints",
                     f"{friction.num_velocities} joints")
    nominal.SetPositions(context, np.asarray(config.trajectory.center))
    return nominal, context, instance, perturbation


def _check_scaled_bodies(config: object, plant: MultibodyPlant, instance: object) -> None:
    """Every body named in ``disturbances.plant_scaling`` is a body of the robot (checked when the config meets it)."""
    for key in config.disturbances.plant_scaling:
        body = key.rpartition(".")[0]
        if not body or plant.NumBodiesWithName(body) != 1:
            bodies = ", ".join(plant.get_body(b).name() for b in plant.GetBodyIndices(instance))
            raise v.fail(type(config).__name__, "disturbances.plant_scaling",
                         f"keys '<body>.<mass|com|inertia>' naming a body of the model (one of {bodies})", key)


def _moving_joints(plant: MultibodyPlant, instance: object) -> tuple[str, ...]:
    """Names of the model's joints that move, in generalized-velocity order."""
    joints = [plant.get_joint(j) for j in plant.GetJointIndices(instance)]
    moving = sorted((j for j in joints if j.num_velocities() > 0), key=lambda j: j.velocity_start())
    return tuple(j.name() for j in moving)


def _law(builder: DiagramBuilder, config: object, nominal: MultibodyPlant, context: object):
    kind = config.controller
    if kind in FL_LAWS:
        mode = ControlMode.PD if kind == Controller.PD else ControlMode.COMPUTED_TORQUE
        system = FeedbackLinearizationLaw(nominal, context, config.gains, mode)
    elif kind == Controller.ADAPTIVE:
        velocity = config.sensing.controller_velocity_weights(config.period_s, config.velocity_scale,
                                                              friction=config.friction_parameters() is not None)
        system = AdaptiveComputedTorqueController(nominal, context, config.adaptive_gains, period_s=config.period_s,
                                                  sensing=config.sensing, velocity_weights=velocity)  # the estimator's
    else:
        system = make_drake_idc(nominal, context, config.gains)
    return builder.AddNamedSystem("law", system)


def _perturbed_estimate(builder: DiagramBuilder, estimate: OutputPort, n: int) -> OutputPort:
    adder = builder.AddNamedSystem("estimate_perturbation_adder", Adder(2, 2 * n))
    builder.Connect(estimate, adder.get_input_port(0))
    builder.ExportInput(adder.get_input_port(1), "estimate_perturbation")
    return adder.get_output_port()


def build_iiwa_controller(config: object = None, *, estimate_perturbation: bool = False) -> IiwaController:
    """The iiwa 7 preset of :func:`build_tracking_controller`: ``config`` None = ``IiwaTrackingConfig()``.

    Parameters
    ----------
    config : IiwaTrackingConfig or TrackingDiagramConfig, optional
        The run (any fully actuated model is served, as by :func:`build_tracking_controller`).
    estimate_perturbation : bool
        As :func:`build_tracking_controller`.

    Returns
    -------
    IiwaController
        The controller Diagram and its parts.
    """
    if config is None:
        from fl_drake.experiments.iiwa_tracking import IiwaTrackingConfig

        config = IiwaTrackingConfig()
    return build_tracking_controller(config, estimate_perturbation=estimate_perturbation)


def build_tracking_controller(config: object, *, estimate_perturbation: bool = False) -> IiwaController:
    """The plant-free controller of ``config.controller`` for a fully actuated robot (see the module docstring).

    Parameters
    ----------
    config : TrackingConfig or TrackingDiagramConfig
        Model, controller kind (every controller of the baselines table), mismatch and seed of the nominal model,
        gains, period, stated sensing (a stated delay shifts the pairing), estimator, residual learning, initial GP,
        payload (known to the oracle when it attaches); the sensor-aware defaults are applied
        (:meth:`~fl_drake.diagrams.TrackingDiagramConfig.resolved`).
    estimate_perturbation : bool
        Add the input ``estimate_perturbation`` (2n), added to ``(q̂, q̂̇)`` before the law, the pairing and the
        query (how a robustness test's world injects velocity noise into a controller that has no velocity sensor).

    Returns
    -------
    IiwaController
        The controller Diagram and its parts.

    Raises
    ------
    ValueError
        If the model is not fully actuated, its size differs from the trajectory's, a nominal model's joints differ
        from the robot's, ``initial_gp`` names no file, or a GP file (:class:`~fl_drake.learning.GPFileError`) does
        not fit it.
    """
    if not all(callable(getattr(config, name, None)) for name in ("resolved", "add_nominal_model", "robot_name")):
        raise v.fail("build_tracking_controller", "config", "a TrackingDiagramConfig (e.g. a TrackingConfig)", config)
    config = config.resolved()
    if config.initial_gp is not None and not Path(config.initial_gp).is_file():
        raise GPFileError(f"{type(config).__name__}.initial_gp: expected an existing GP file, received "
                          f"{str(config.initial_gp)!r} (no such file)")
    tc = config.period_s
    nominal, context, instance, perturbation = nominal_model(config)
    n = nominal.num_velocities()
    metadata = residual_gp_metadata(config.robot_name(nominal, instance), nominal, config.learning.acceleration_input,
                                    tc)
    builder = DiagramBuilder()
    systems = {}
    trajectory = systems["trajectory"] = builder.AddNamedSystem(
        "trajectory", SinusoidalTrajectory(config.trajectory, period_s=tc))
    velocity = config.sensing.controller_velocity_weights(tc, config.velocity_scale,
                                                          friction=config.friction_parameters() is not None)
    estimator = systems["estimator"] = builder.AddNamedSystem(
        "estimator", FiniteDifferenceEstimator(n, config.estimator, period_s=tc, velocity_weights=velocity))
    builder.ExportInput(estimator.get_measured_position_input_port(), "measured_position")
    estimate = estimator.get_estimated_state_output_port()
    if estimate_perturbation:
        estimate = _perturbed_estimate(builder, estimate, n)
    law = systems["law"] = _law(builder, config, nominal, context)
    builder.Connect(estimate, law.GetInputPort("estimated_state"))
    builder.Connect(trajectory.get_desired_state_output_port(), law.GetInputPort("desired_state"))
    zeros = builder.AddNamedSystem("zeros", ConstantVectorSource(np.zeros(n))).get_output_port()
    u_port = law.GetOutputPort("commanded_acceleration") if law.HasOutputPort("commanded_acceleration") else zeros
    correction = zeros
    requested = (law.GetOutputPort("requested_force") if law.HasOutputPort("requested_force")
                 else law.GetOutputPort("generalized_force"))
    learners = {}
    if config.controller == Controller.LEARNED:
        gp = (load_residual_gp(config.initial_gp, metadata) if config.initial_gp is not None else
              residual_gp_for_task(config.trajectory, nominal, context, config.mismatch, config.learning))
        target_config = TorquePairingConfig.for_estimator(config.estimator, tc, config.learning,
                                                          config.sensing.delay_steps(tc))
        pairing = systems["pairing"] = builder.AddNamedSystem(
            "pairing", TorqueResidualTarget(nominal, context, target_config))
        learner = systems["learner"] = learners["torque"] = builder.AddNamedSystem(
            "learner", GaussianProcessResidualLearner(gp, period_s=tc, inertia_correction=pairing.estimates_inertia,
                                                      extrapolation_limit=config.learning.extrapolation_limit
                                                      if unsmoothed(config.estimator) else 0.0))
        if pairing.estimates_inertia:
            builder.Connect(pairing.get_inertia_correction_output_port(), learner.get_inertia_correction_input_port())
        correction = learner.get_prediction_output_port()
        query = builder.AddNamedSystem("query", Multiplexer([2 * n, n]))
        builder.Connect(estimate, query.get_input_port(0))
        builder.Connect(u_port, query.get_input_port(1))
        builder.Connect(query.get_output_port(0), learner.get_query_input_port())
        applied = builder.AddNamedSystem("applied", Multiplexer([2 * n, n, n, n]))
        for i, port in enumerate((estimate, u_port, correction, requested)):
            builder.Connect(port, applied.get_input_port(i))
        builder.Connect(applied.get_output_port(0), pairing.get_applied_input_port())
        builder.Connect(estimator.get_sample_output_port(), pairing.get_sample_input_port())
        builder.Connect(estimator.get_sample_valid_output_port(), pairing.get_sample_valid_input_port())
        builder.Connect(pairing.get_training_pair_output_port(), learner.get_training_pair_input_port())
        builder.ExportOutput(pairing.get_training_pair_output_port(), "training_pair")
    elif config.controller == Controller.ORACLE and config.payload is not None:
        after = context.Clone()
        config.payload.attach(nominal, after)
        oracle = systems["payload_knowledge"] = builder.AddNamedSystem("payload_knowledge", ModelChangeCorrection(
            nominal, context, after, config.payload.attach_at_s, tc))
        builder.Connect(estimate, oracle.get_estimated_state_input_port())
        builder.Connect(u_port, oracle.get_commanded_acceleration_input_port())
        correction = oracle.get_correction_output_port()
    if config.controller in FL_LAWS:
        builder.Connect(correction, law.GetInputPort("correction"))
    builder.ExportOutput(law.GetOutputPort("generalized_force"), "torque")
    builder.ExportOutput(estimate, "estimated_state")
    builder.ExportOutput(trajectory.get_desired_state_output_port(), "desired_state")
    builder.ExportOutput(u_port, "commanded_acceleration")
    builder.ExportOutput(correction, "correction")
    builder.ExportOutput(requested, "requested_torque")
    diagram = builder.Build()
    diagram.set_name("controller")
    return IiwaController(diagram=diagram, period_s=tc, nominal_plant=nominal, nominal_context=context,
                          learners=learners, systems=systems,
                          extra_inputs=("estimate_perturbation",) if estimate_perturbation else (),
                          perturbation=perturbation, gp_metadata=metadata, config=config)
