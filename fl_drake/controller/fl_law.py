"""The feedback-linearization law ``τ = M̂(q)u + n̂(q, q̇) + ε``: one system, a Diagram of Drake's C++ blocks.

The one FL law of fl_drake (the fully actuated controllers' law; the Pendubot's is the collocated PFL). It is a
Diagram of our own built from Drake's C++ blocks rather than a Python LeafSystem doing the same work in one
``CalcInverseDynamics`` call: measured in the learned iiwa loop (``build_iiwa_controller(IiwaTrackingConfig())``
composed by ``build_tracking_diagram``, 4 s after a 0.5-s warm-up, CPU time, 5 alternating runs on a quiet 2-core
machine, with the LeafSystem law of commit 66cc038 -- ``FeedbackLinearizationController``, since removed -- swapped
in by a scratch script; no command of the project repeats it), the blocks took 338 µs per period against 387 µs for
the LeafSystem (median; 13 % of the loop), the Python output ports and caches costing more than the C++
evaluations. Built from

* ``outer_loop`` (:class:`~pydrake.systems.primitives.MatrixGain` on the multiplexed ``(q_d, q̇_d, q̈_d, q, q̇)``):
  ``u = q̈_d + K_D (q̇_d − q̇) + K_P (q_d − q)``;
* ``inverse_dynamics`` (:class:`~pydrake.systems.controllers.InverseDynamics` on the nominal plant, with a context
  holding the nominal parameters): ``M̂u + n̂`` -- Coriolis, gravity and every force element of the nominal model;
* ``add_correction`` (:class:`~pydrake.systems.primitives.Adder`): ``+ ε`` (the requested torque);
* ``saturation`` (:class:`~pydrake.systems.primitives.Saturation`) at the effort limits, and a permutation
  :class:`~pydrake.systems.primitives.MatrixGain` to actuator order when it differs from the velocity order.

``mode="pd"``: ``τ = D (K_P (q_d − q) + K_D (q̇_d − q̇)) + ĝ(q) + ε`` with ``D = diag M̂(q_0)`` (``q_0`` = the positions
in ``plant_context``), gravity compensation from ``InverseDynamics`` in ``kGravityCompensation`` mode.

The law owns a nominal plant's context (its parameters are the controller's belief, e.g. perturbed by
:func:`fl_drake.perturbation.perturb_inertial_parameters`); that plant is never in a simulated Diagram.

Timing: every block is a direct-feedthrough function of its inputs (no state); ``u`` does not depend on ``ε``, so a
learner that reads ``u`` and feeds ``ε`` back creates no algebraic loop. Inside the plant-free controller
(:mod:`fl_drake.controller.controller_diagram`) its inputs are the step's held values, so its outputs are too.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.controllers import InverseDynamics
from pydrake.systems.framework import Context, Diagram, DiagramBuilder
from pydrake.systems.primitives import Adder, MatrixGain, Multiplexer, PassThrough, Saturation

from fl_drake import _validation as v
from fl_drake.choices import ControlMode
from fl_drake.controller.feedback_linearization import FLGains, actuation_permutation, effort_limits

__all__ = ["FeedbackLinearizationLaw"]


class FeedbackLinearizationLaw(Diagram):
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
        self._limits = limits
        self._plant = plant  # the C++ InverseDynamics keeps a reference only: keep the plant alive with the law

    @property
    def gains(self) -> FLGains:
        """The outer-loop gains."""
        return self._gains

    @property
    def mode(self) -> ControlMode:
        """``"computed_torque"`` or ``"pd"``."""
        return self._mode

    @property
    def effort_limits(self) -> np.ndarray:
        """``(n,)`` effort limits in generalized-velocity order [N·m] (inf = unlimited or not saturated)."""
        return self._limits.copy()

    def get_estimated_state_input_port(self):
        """Input port ``estimated_state`` (2n)."""
        return self.GetInputPort("estimated_state")

    def get_desired_state_input_port(self):
        """Input port ``desired_state`` (3n)."""
        return self.GetInputPort("desired_state")

    def get_correction_input_port(self):
        """Input port ``correction`` (n)."""
        return self.GetInputPort("correction")

    def get_actuation_output_port(self):
        """Output port ``actuation`` (n), actuator order, clipped."""
        return self.GetOutputPort("actuation")

    def get_generalized_force_output_port(self):
        """Output port ``generalized_force`` (n): the clipped τ in generalized-velocity order."""
        return self.GetOutputPort("generalized_force")

    def get_requested_force_output_port(self):
        """Output port ``requested_force`` (n): τ before clipping, generalized-velocity order."""
        return self.GetOutputPort("requested_force")

    def get_commanded_acceleration_output_port(self):
        """Output port ``commanded_acceleration`` (n): u."""
        return self.GetOutputPort("commanded_acceleration")
