"""The feedback-linearization law ``τ = M̂(q)u + n̂(q, q̇) + ε`` as a Diagram of Drake's C++ blocks (no Python per tick).

Same ports and the same law as :class:`~fl_drake.systems.FeedbackLinearizationController`, built from

* ``outer_loop`` (:class:`~pydrake.systems.primitives.MatrixGain` on the multiplexed ``(q_d, q̇_d, q̈_d, q, q̇)``):
  ``u = q̈_d + K_D (q̇_d − q̇) + K_P (q_d − q)``;
* ``inverse_dynamics`` (:class:`~pydrake.systems.controllers.InverseDynamics` on the nominal plant, with a context
  holding the nominal parameters): ``M̂u + n̂`` -- Coriolis, gravity and every force element of the nominal model;
* ``add_correction`` (:class:`~pydrake.systems.primitives.Adder`): ``+ ε`` (the requested torque);
* ``saturation`` (:class:`~pydrake.systems.primitives.Saturation`) at the effort limits, and a permutation
  :class:`~pydrake.systems.primitives.MatrixGain` to actuator order when it differs from the velocity order.

``mode="pd"``: ``τ = D (K_P (q_d − q) + K_D (q̇_d − q̇)) + ĝ(q) + ε`` with ``D = diag M̂(q_0)`` (``q_0`` = the positions
in ``plant_context``), gravity compensation from ``InverseDynamics`` in ``kGravityCompensation`` mode.

Timing: every block is a direct-feedthrough function of its inputs (no state); ``u`` does not depend on ``ε``.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, MatrixGain, Multiplexer, PassThrough, Saturation

from fl_drake import _validation as v
from fl_drake.choices import ControlMode
from fl_drake.systems.feedback_linearization import (
    FeedbackLinearizationPorts,
    FLGains,
    actuation_permutation,
    effort_limits,
)

__all__ = ["FeedbackLinearizationLaw"]


class FeedbackLinearizationLaw(FeedbackLinearizationPorts, Diagram):
    """Computed torque on a nominal model with an additive correction, from C++ blocks (see the module).

    Ports
    -----
    input ``estimated_state`` : (2n,)
        ``(q, q̇)`` [rad, rad/s].
    input ``desired_state`` : (3n,)
        ``(q_d, q̇_d, q̈_d)`` [rad, rad/s, rad/s²].
    input ``correction`` : (n,)
        ``ε`` [N·m], generalized-force order.
    output ``actuation`` : (n,)
        Saturated τ in actuator order [N·m].
    output ``generalized_force`` : (n,)
        Saturated τ in generalized-velocity order [N·m].
    output ``requested_force`` : (n,)
        τ before clipping, generalized-velocity order [N·m].
    output ``commanded_acceleration`` : (n,)
        ``u`` [rad/s²].

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant, fully actuated with a permutation actuation matrix.
    plant_context : Context, optional
        Context holding the nominal parameters (copied by Drake at construction); default: the default context.
    gains : FLGains, optional
        Outer-loop gains; ``FLGains()`` by default.
    mode : ControlMode
        ``"computed_torque"`` or ``"pd"``.
    saturate : bool
        Clip at the effort limits (non-positive or infinite limits mean unlimited).
    """

    def __init__(self, plant: MultibodyPlant, plant_context: Context | None = None, gains: FLGains | None = None,
                 mode: ControlMode = ControlMode.COMPUTED_TORQUE, saturate: bool = True) -> None:
        super().__init__()
        o = "FeedbackLinearizationLaw"
        n = v.check_plant(plant, fully_actuated=True)
        permutation = actuation_permutation(plant)
        gains = FLGains() if gains is None else v.instance(o, "gains", gains, FLGains)
        mode = v.choice(o, "mode", mode, ControlMode)
        saturate = v.boolean(o, "saturate", saturate)
        context = plant.CreateDefaultContext() if plant_context is None else plant_context
        plant.ValidateContext(context)
        kp, kd = (np.diag(g) for g in gains.as_arrays(n))
        eye = np.eye(n)
        self._gains, self._mode, self._n = gains, mode, n

        builder = DiagramBuilder()
        stack = builder.AddNamedSystem("stack", Multiplexer([3 * n, 2 * n]))
        adder = builder.AddNamedSystem("add_correction", Adder(2, n))
        if mode == ControlMode.COMPUTED_TORQUE:
            outer = builder.AddNamedSystem("outer_loop", MatrixGain(np.hstack([kp, kd, eye, -kp, -kd])))
            model = builder.AddNamedSystem("inverse_dynamics", InverseDynamics(
                plant, InverseDynamics.InverseDynamicsMode.kInverseDynamics, context))
            builder.Connect(outer.get_output_port(), model.get_input_port_desired_acceleration())
            builder.Connect(model.get_output_port_generalized_force(), adder.get_input_port(0))
            u_port = outer.get_output_port()
        else:
            inertia = np.diag(np.diag(plant.CalcMassMatrix(context)))
            zero = np.zeros((n, n))
            outer = builder.AddNamedSystem("outer_loop", MatrixGain(np.hstack([kp, kd, eye, -kp, -kd])))
            pd = builder.AddNamedSystem("pd", MatrixGain(inertia @ np.hstack([kp, kd, zero, -kp, -kd])))
            model = builder.AddNamedSystem("gravity_compensation", InverseDynamics(
                plant, InverseDynamics.InverseDynamicsMode.kGravityCompensation, context))
            builder.Connect(stack.get_output_port(0), pd.get_input_port())
            gravity = builder.AddNamedSystem("add_gravity", Adder(2, n))
            builder.Connect(pd.get_output_port(), gravity.get_input_port(0))
            builder.Connect(model.get_output_port_generalized_force(), gravity.get_input_port(1))
            builder.Connect(gravity.get_output_port(), adder.get_input_port(0))
            u_port = outer.get_output_port()
        builder.Connect(stack.get_output_port(0), outer.get_input_port())
        builder.ExportInput(stack.get_input_port(1), "estimated_state")
        builder.ConnectInput("estimated_state", model.get_input_port_estimated_state())
        builder.ExportInput(stack.get_input_port(0), "desired_state")
        builder.ExportInput(adder.get_input_port(1), "correction")
        limits = effort_limits(plant)[permutation.argmax(axis=0)] if saturate else np.full(n, np.inf)
        clip = builder.AddNamedSystem("saturation", Saturation(-limits, limits))
        builder.Connect(adder.get_output_port(), clip.get_input_port())
        if np.array_equal(permutation, eye):
            to_actuators = builder.AddNamedSystem("to_actuators", PassThrough(n))
        else:
            to_actuators = builder.AddNamedSystem("to_actuators", MatrixGain(permutation))
        builder.Connect(clip.get_output_port(), to_actuators.get_input_port())
        builder.ExportOutput(to_actuators.get_output_port(), "actuation")
        builder.ExportOutput(clip.get_output_port(), "generalized_force")
        builder.ExportOutput(adder.get_output_port(), "requested_force")
        builder.ExportOutput(u_port, "commanded_acceleration")
        builder.BuildInto(self)
