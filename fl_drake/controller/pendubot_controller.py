"""The Pendubot's (or acrobot's) plant-free swing-up controller: :func:`build_pendubot_controller`.

One Diagram, ``measured_position`` (2) → ``torque`` (2, the passive entry 0), under the contract of
:mod:`fl_drake.controller.controller_diagram`::

    measured_position ─▶ estimator ─(q̂, q̂̇)_k─▶ [+ estimate_perturbation] ─▶ stabilizer ─ u_k ─▶ law (PFL) ─▶ B ─▶ torque
                             │ sample (q, q̇, q̈)_{k−lag}                    plan, TVLQR, LQR   ▲ ε_a,k  │ τ_a,k, clipped
                             ▼                                                                 │        ▼
                          pairing ◀── (q̂, τ_a, u, clipped)_k ──────────────────────────────────┼────────┘
                             │ training_pair [X, Y_a, valid] of step k − lag                   │
                             ▼                                                                 │
                          learner (ε_a GP) ◀── query (q̂_k, q̂̇_k, u_k) ───────────────────────────┘

Systems (named): ``estimator`` (:class:`~fl_drake.residual.FiniteDifferenceEstimator`), ``stabilizer``
(:class:`~fl_drake.controller.TrajectoryStabilizer`: the plan's feed-forward and TVLQR gains, then the balancing
LQR; sampled at the ticks; with a policy's plan library the any-start
:class:`~fl_drake.controller.LibraryStabilizer`), ``law`` (:class:`~fl_drake.controller.CollocatedPFLController` on
the nominal model),
``to_joints`` (a C++ ``MatrixGain``: the actuation in joint order), and with an ε_a GP ``pairing``
(:class:`~fl_drake.residual.ActuatedResidualTarget`) and ``learner``
(:class:`~fl_drake.residual.GaussianProcessResidualLearner`; ``learn_online=False``: prediction only).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, DiagramBuilder
from pydrake.systems.primitives import Adder, ConstantVectorSource, MatrixGain, Multiplexer

from fl_drake import _validation as v
from fl_drake.config import EstimatorConfig, ResidualLearningConfig, SensingConfig
from fl_drake.controller.controller_diagram import ControllerDiagram
from fl_drake.controller.library_stabilizer import LibraryStabilizer
from fl_drake.controller.library_switching import LibrarySwitchingConfig
from fl_drake.controller.partial_feedback_linearization import CollocatedPFLController
from fl_drake.controller.trajectory_stabilizer import TrajectoryStabilizer
from fl_drake.learning import OnlineGaussianProcess
from fl_drake.models import PendubotParameters, add_pendubot
from fl_drake.planning.stabilization import FeedbackSchedule
from fl_drake.planning.swingup_library import SwingUpLibrary
from fl_drake.residual.actuated_residual_target import ActuatedPairingConfig, ActuatedResidualTarget
from fl_drake.residual.finite_difference import FiniteDifferenceEstimator
from fl_drake.residual.gp_residual_learner import GaussianProcessResidualLearner

__all__ = ["build_pendubot_controller", "nominal_pendubot_plant"]


def nominal_pendubot_plant(parameters: PendubotParameters, actuated_joint: int = 0
                           ) -> tuple[MultibodyPlant, Context]:
    """The controller's continuous Pendubot (or acrobot) plant of ``parameters`` and its default context.

    Parameters
    ----------
    parameters : PendubotParameters
        The nominal model (``torque_limit`` the actuated joint's).
    actuated_joint : int
        0 = the shoulder carries the actuator (the Pendubot), 1 = the elbow (the acrobot).
    """
    plant = MultibodyPlant(0.0)
    add_pendubot(plant, parameters, actuated_joint=actuated_joint)
    plant.Finalize()
    return plant, plant.CreateDefaultContext()


@dataclass(frozen=True)
class _Parts:
    nominal_parameters: PendubotParameters
    schedule: FeedbackSchedule
    actuated_gp: OnlineGaussianProcess | None
    period_s: float
    sensing: SensingConfig
    estimator: EstimatorConfig
    actuated: ResidualLearningConfig
    actuated_joint: int
    library: SwingUpLibrary | None


def _parts(policy: object) -> _Parts:
    """What the controller is made of, read from a policy or a trial config (checked, with named errors)."""
    o = "build_pendubot_controller"
    settings = getattr(policy, "settings", None)
    missing = [name for name in ("nominal_parameters", "schedule", "actuated_gp") if not hasattr(policy, name)]
    if missing or settings is None:
        raise v.fail(o, "policy", "a SwingUpPolicy or a SwingUpTrialConfig (nominal_parameters, schedule, "
                     "actuated_gp, settings)", type(policy).__name__)
    v.instance(o, "policy.nominal_parameters", policy.nominal_parameters, PendubotParameters)
    v.instance(o, "policy.schedule", policy.schedule, FeedbackSchedule)
    gp = v.instance(o, "policy.actuated_gp", policy.actuated_gp, OnlineGaussianProcess, optional=True)
    if gp is not None and (gp.input_dim, gp.output_dim) != (5, 1):
        raise v.fail(o, "policy.actuated_gp", "a GP with input_dim 5 and output_dim 1", gp)
    estimator = v.instance(o, "policy.settings.estimator", settings.estimator, EstimatorConfig)
    return _Parts(nominal_parameters=policy.nominal_parameters, schedule=policy.schedule, actuated_gp=gp,
                  period_s=v.positive(o, "policy.settings.period_s", settings.period_s, unit="s"),
                  sensing=v.instance(o, "policy.settings.sensing", settings.sensing, SensingConfig),
                  estimator=estimator,
                  actuated=v.instance(o, "policy.settings.actuated", settings.actuated, ResidualLearningConfig),
                  actuated_joint=v.integer(o, "policy.actuated_joint", getattr(policy, "actuated_joint", 0), 0, 1),
                  library=v.instance(o, "policy.library", getattr(policy, "library", None), SwingUpLibrary,
                                     optional=True))


def build_pendubot_controller(policy: object, learn_online: bool = True, *,
                              estimate_perturbation: bool = False, discrete_plant: bool = False,
                              switching: LibrarySwitchingConfig | None = None) -> ControllerDiagram:
    """The plant-free swing-up controller of a policy (see the module docstring).

    Parameters
    ----------
    policy : SwingUpPolicy or SwingUpTrialConfig
        The plan and its gains (``schedule``), the nominal model (``nominal_parameters``), the ε_a GP
        (``actuated_gp``), the settings of its trials (``settings``: period, stated sensor, resolved estimator,
        ε_a training pairs) and the robot (``actuated_joint``, 0 when absent: the nominal plant's actuator on the
        shoulder, the Pendubot; 1: on the elbow, the acrobot; the PFL and the ε_a pairs follow its actuation
        matrix).
    learn_online : bool
        Whether ε_a adds samples during the run (False: prediction from the policy's GP only).
    estimate_perturbation : bool
        Add the input ``estimate_perturbation`` (4), added to ``(q̂, q̂̇)`` (velocity noise of a robustness test).
    discrete_plant : bool
        The robot is a discrete plant stepping at the period (fl_drake's own default simulation): ε_a pairs each
        sample with its own step's torque. False (a physical robot, a continuous simulation such as DFKI's RK4
        loop): with the mean of the torques of the two steps the sample's stencil spans
        (:class:`~fl_drake.residual.ActuatedPairingConfig`'s ``discrete_plant``).
    switching : LibrarySwitchingConfig or None
        With a policy that holds a plan library (``policy.library``, :func:`~fl_drake.experiments.any_start_policy`)
        the stabilizer is a :class:`~fl_drake.controller.LibraryStabilizer` (any start state) with these radii
        (None = its defaults), and the diagram exports ``active_plan``; ignored without a library.

    Returns
    -------
    ControllerDiagram
        With ``learners = {"actuated": learner}`` when the policy has an ε_a GP.
    """
    parts = _parts(policy)
    parts.sensing.delay_steps(parts.period_s)
    learn_online = v.boolean("build_pendubot_controller", "learn_online", learn_online)
    tc = parts.period_s
    nominal, context = nominal_pendubot_plant(parts.nominal_parameters, parts.actuated_joint)
    builder = DiagramBuilder()
    systems = {}
    estimator = systems["estimator"] = builder.AddNamedSystem(
        "estimator", FiniteDifferenceEstimator(2, parts.estimator, period_s=tc))
    builder.ExportInput(estimator.get_measured_position_input_port(), "measured_position")
    estimate = estimator.get_estimated_state_output_port()
    if estimate_perturbation:
        adder = builder.AddNamedSystem("estimate_perturbation_adder", Adder(2, 4))
        builder.Connect(estimate, adder.get_input_port(0))
        builder.ExportInput(adder.get_input_port(1), "estimate_perturbation")
        estimate = adder.get_output_port()
    s = parts.schedule
    if parts.library is None:
        stabilizer = TrajectoryStabilizer(s.times, s.states, s.commands, s.gains, s.goal_state, goal_gain=s.goal_gain,
                                          period_s=tc, velocity_lag_s=estimator.velocity_lag_s)
    else:
        stabilizer = LibraryStabilizer(parts.library, period_s=tc, velocity_lag_s=estimator.velocity_lag_s,
                                       switching=switching, actuated_joint=parts.actuated_joint,
                                       nominal_parameters=parts.nominal_parameters)
    systems["stabilizer"] = builder.AddNamedSystem("stabilizer", stabilizer)
    law = systems["law"] = builder.AddNamedSystem("law", CollocatedPFLController(nominal, context))
    builder.Connect(estimate, stabilizer.get_estimated_state_input_port())
    builder.Connect(estimate, law.get_estimated_state_input_port())
    command = stabilizer.get_acceleration_command_output_port()
    builder.Connect(command, law.get_acceleration_command_input_port())
    actuation = law.get_actuation_output_port()
    learners = {}
    if parts.actuated_gp is None:
        residual = builder.AddNamedSystem("zero_residual", ConstantVectorSource(np.zeros(1))).get_output_port()
    else:
        target_config = ActuatedPairingConfig.for_estimator(
            parts.estimator, tc, parts.actuated, parts.sensing.delay_steps(tc),
            discrete_plant=v.boolean("build_pendubot_controller", "discrete_plant", discrete_plant))
        pairing = systems["pairing"] = builder.AddNamedSystem(
            "pairing", ActuatedResidualTarget(nominal, context, target_config))
        learner = systems["learner"] = learners["actuated"] = builder.AddNamedSystem(
            "learner", GaussianProcessResidualLearner(parts.actuated_gp, period_s=tc, learn=learn_online))
        query = builder.AddNamedSystem("query", Multiplexer([4, 1]))
        builder.Connect(estimator.get_sample_output_port(), pairing.get_sample_input_port())
        builder.Connect(estimator.get_sample_valid_output_port(), pairing.get_sample_valid_input_port())
        builder.Connect(estimate, pairing.get_applied_state_input_port())
        builder.Connect(actuation, pairing.get_applied_actuation_input_port())
        builder.Connect(command, pairing.get_acceleration_command_input_port())
        builder.Connect(law.get_saturated_output_port(), pairing.get_applied_saturated_input_port())
        builder.Connect(pairing.get_training_pair_output_port(), learner.get_training_pair_input_port())
        builder.Connect(estimate, query.get_input_port(0))
        builder.Connect(command, query.get_input_port(1))
        builder.Connect(query.get_output_port(0), learner.get_query_input_port())
        builder.ExportOutput(pairing.get_training_pair_output_port(), "training_pair")
        residual = learner.get_prediction_output_port()
    builder.Connect(residual, law.get_residual_input_port())
    to_joints = systems["to_joints"] = builder.AddNamedSystem("to_joints", MatrixGain(nominal.MakeActuationMatrix()))
    builder.Connect(actuation, to_joints.get_input_port())
    builder.ExportOutput(to_joints.get_output_port(), "torque")
    builder.ExportOutput(estimate, "estimated_state")
    builder.ExportOutput(stabilizer.get_reference_state_output_port(), "desired_state")
    builder.ExportOutput(command, "commanded_acceleration")
    builder.ExportOutput(residual, "correction")
    builder.ExportOutput(law.get_saturated_output_port(), "saturated")
    if parts.library is not None:
        builder.ExportOutput(stabilizer.get_active_plan_output_port(), "active_plan")
    diagram = builder.Build()
    diagram.set_name("controller")
    return ControllerDiagram(diagram=diagram, period_s=tc, nominal_plant=nominal, nominal_context=context,
                             learners=learners, systems=systems,
                             extra_inputs=("estimate_perturbation",) if estimate_perturbation else ())
