"""The world of the simulated iiwa (internal module of :mod:`fl_drake.interfaces.iiwa_lcm_sim`): encoder and friction.

What :func:`fl_drake.diagrams.build_tracking_diagram` adds around the true plant, added to the robot's Diagram of
:class:`~fl_drake.interfaces.SimulatedIiwaSession` from the same fields of the tracking config the controller gets,
and the controller is told nothing more than in the plain simulation (its ``sensing`` and ``friction`` only set its
sensor-aware defaults, :meth:`~fl_drake.diagrams.TrackingDiagramConfig.resolved`)::

    true plant ─state─▶ JointEncoder(sensing without its delay, seed) ─▶ status_sender.position_measured
        ▲                (replaces the driver's own position, the plant's q)      └─▶ IIWA_STATUS
        └─ applied_generalized_force ◀─ JointFriction(friction_parameters())   (unmodelled: the driver does not know)

* **Encoder.** :class:`~fl_drake.world.JointEncoder` on the plant's state, sampled at the status period: positions
  quantised to ``Δ = 2π / 2**encoder_bits`` and ``noise_std`` added (a deterministic function of
  ``(tracking.seed, k)``, as in the tracking diagram). Its delay is 0: the only delay of the simulated robot is the
  bus's one-period round trip, which :func:`~fl_drake.interfaces.simulated_robot_config` states to the controller
  as ``sensing.delay_s`` (so that field is *not* applied here a second time). An ideal sensor adds nothing (the
  status carries the plant's exact q). The status's ``joint_velocity_estimated`` stays the driver's (the true
  velocity); the controller does not read it.
* **Friction.** :class:`~fl_drake.world.JointFriction` (``friction=True``: the iiwa preset
  :meth:`~fl_drake.world.FrictionParameters.iiwa_default`) into the plant's ``applied_generalized_force`` port, as
  the tracking diagram connects it. The driver's torque feedback (``joint_torque_measured``) does not contain it.
* **Refused** (:func:`check_world`): the world fields the simulated robot cannot apply -- ``disturbances``, a
  ``payload``, a true model other than :func:`fl_drake.models.add_iiwa7`'s iiwa, a ``plant_time_step_s`` other than
  the status period -- instead of being ignored.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import ModelInstanceIndex
from pydrake.systems.framework import DiagramBuilder

from fl_drake import _validation as v
from fl_drake.diagrams.tracking_config import TrackingDiagramConfig
from fl_drake.world.joint_encoder import JointEncoder
from fl_drake.world.joint_friction import JointFriction

__all__ = ["RobotWorld", "add_robot_world", "check_world"]


@dataclass(frozen=True)
class RobotWorld:
    """What :func:`add_robot_world` added to the robot's Diagram.

    Attributes
    ----------
    encoder : JointEncoder or None
        ``"encoder"``, the status's position sensor (None: ideal, the driver's own q).
    friction : JointFriction or None
        ``"friction"``, the unmodelled joint friction of the true plant (None: frictionless).
    """

    encoder: JointEncoder | None
    friction: JointFriction | None


def check_world(owner: str, tracking: TrackingDiagramConfig, period_s: float) -> None:
    """Refuse the world fields of ``tracking`` that the simulated robot cannot apply.

    Parameters
    ----------
    owner : str
        The caller, named in the error (e.g. ``"SimulatedIiwaSession"``).
    tracking : TrackingDiagramConfig
        The controller's tracking config (``config.tracking`` of the session).
    period_s : float
        The simulated driver's status period = the true plant's time step [s].

    Raises
    ------
    ValueError
        Naming the field, what the simulated robot applies and what was received.
    """
    name = f"{owner}.config.tracking"
    if tracking.disturbances.active:
        raise v.fail(name, "disturbances", "none (the simulated robot applies sensing and friction only)",
                     tracking.disturbances.active)
    if tracking.payload is not None:
        raise v.fail(name, "payload", "None (the simulated robot carries no payload)", tracking.payload)
    if not tracking.is_default_model:
        raise v.fail(name, "model_path", "None and model_builder None (the simulated robot is fl_drake.models."
                     "add_iiwa7's iiwa)", tracking.model_path or tracking.model_builder)
    if tracking.plant_time_step_s is not None and abs(tracking.plant_time_step_s - period_s) > 1e-12:
        raise v.fail(name, "plant_time_step_s", f"None or the status period {period_s:g} s (the simulated "
                     "robot's plant steps at it)", tracking.plant_time_step_s)


def add_robot_world(builder: DiagramBuilder, plant: MultibodyPlant, instance: ModelInstanceIndex,
                    tracking: TrackingDiagramConfig, period_s: float) -> RobotWorld:
    """Add the encoder and the friction of ``tracking`` around the true plant (module docstring).

    Call it after ``BuildIiwaControl`` added the driver to ``builder``: the encoder replaces the connection of the
    driver's status sender's ``position_measured``.

    Parameters
    ----------
    builder : DiagramBuilder
        The robot's builder, holding ``plant`` and the driver of ``instance``.
    plant : MultibodyPlant
        The true plant (finalized, the iiwa its only model).
    instance : ModelInstanceIndex
        The iiwa's instance.
    tracking : TrackingDiagramConfig
        ``sensing`` (resolution and noise; its ``delay_s`` is the bus's, not applied), ``seed`` (the encoder's
        noise) and ``friction``.
    period_s : float
        The status period [s] (the encoder's sampling period).

    Returns
    -------
    RobotWorld
        The systems added.
    """
    n = plant.num_positions(instance)
    state = plant.get_state_output_port(instance)
    sensing = replace(tracking.sensing, delay_s=0.0)
    encoder = None
    if not sensing.is_ideal:
        encoder = builder.AddNamedSystem("encoder", JointEncoder(n, sensing, period_s=period_s, seed=tracking.seed))
        builder.Connect(state, encoder.get_plant_state_input_port())
        sender = builder.GetSubsystemByName(f"{plant.GetModelInstanceName(instance)}_iiwa_status_sender")
        position = sender.GetInputPort("position_measured")
        source, index = builder.connection_map()[(sender, position.get_index())]
        builder.Disconnect(source.get_output_port(index), position)
        builder.Connect(encoder.get_measured_position_output_port(), position)
    parameters = tracking.friction_parameters()
    friction = None
    if parameters is not None:
        friction = builder.AddNamedSystem("friction", JointFriction(n, parameters))
        builder.Connect(state, friction.get_plant_state_input_port())
        builder.Connect(friction.get_generalized_force_output_port(), plant.get_applied_generalized_force_input_port())
    return RobotWorld(encoder=encoder, friction=friction)
