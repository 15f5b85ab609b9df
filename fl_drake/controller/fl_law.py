"""The feedback-linearization law ``τ = M̂(q)u + n̂(q, q̇) + ε`` on a nominal MultibodyPlant: one LeafSystem.

The law owns a nominal plant and a context of it (its parameters are the controller's belief, e.g. perturbed by
:func:`fl_drake.perturbation.perturb_inertial_parameters`); that plant is never in a simulated Diagram. ``n̂`` holds
Coriolis/centrifugal terms, gravity and every force element of the nominal model, including joint damping:
``M̂u + n̂`` is one C++ pass, ``CalcForceElementsContribution`` then ``CalcInverseDynamics`` (``CalcBiasTerm``
alone has neither gravity nor damping).

Timing: ``τ`` is a direct-feedthrough function of the current estimate, the desired state and ``ε``; the law has no
state. ``u`` does not depend on ``ε`` (declared prerequisites), so a learner that reads ``u`` and feeds ``ε`` back
creates no algebraic loop. Inside the plant-free controller (:mod:`fl_drake.controller.controller_diagram`) its
inputs are the step's held values, so its outputs are those of the step too.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces_
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

from fl_drake import _validation as v
from fl_drake.choices import ControlMode
from fl_drake.controller.feedback_linearization import FLGains, actuation_permutation, effort_limits, saturate_into

__all__ = ["FeedbackLinearizationLaw"]


class FeedbackLinearizationLaw(LeafSystem):
    """Computed-torque controller on a nominal model with an additive learned correction ``ε``.

    ``mode="computed_torque"``: ``τ = M̂(q) u + n̂(q, q̇) + ε``.
    ``mode="pd"`` (baseline): ``τ = D (K_P (q_d - q) + K_D (q̇_d - q̇)) + ĝ(q) + ε`` with the constant diagonal
    ``D = diag M̂(q_0)`` (``q_0`` = the positions in ``plant_context`` at construction), i.e. PD with nominal gravity
    compensation and the same gains in [1/s²], [1/s].
    In both modes the actuation is ``τ`` mapped to actuator order and clipped to ``±effort_limit``.

    Ports
    -----
    input ``estimated_state`` : (2n,)
        ``(q, q̇)`` used by the control law [rad, rad/s].
    input ``desired_state`` : (3n,)
        ``(q_d, q̇_d, q̈_d)`` [rad, rad/s, rad/s²].
    input ``correction`` : (n,)
        ``ε`` [N·m], generalized-force order.
    output ``actuation`` : (n,)
        Saturated ``τ`` in actuator order [N·m]; connect to ``plant.get_actuation_input_port()``.
    output ``generalized_force`` : (n,)
        The same saturated ``τ`` in generalized-velocity order [N·m].
    output ``commanded_acceleration`` : (n,)
        ``u`` [rad/s²]; depends on ``estimated_state`` and ``desired_state`` only.
    output ``saturated`` : (1,)
        1.0 if any joint was clipped at this evaluation, else 0.0.
    output ``requested_force`` : (n,)
        τ before clipping, generalized-velocity order [N·m].

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant, fully actuated: ``nq = nv = n`` and the actuation matrix a permutation.
    plant_context : Context, optional
        A context of ``plant`` holding the nominal parameters; it is cloned (the caller's context is never
        mutated). Default: the plant's default context.
    gains : FLGains, optional
        Outer-loop gains; ``FLGains()`` by default.
    mode : ControlMode
        Control law (see above).
    saturate : bool
        Clip the actuation at the actuators' effort limits (non-positive or infinite limits mean unlimited).

    Notes
    -----
    Performance cache (documented exception to "memory lives in the Context"): the cloned nominal context, a
    ``MultibodyForces`` buffer and an ``(n,)`` work vector are scratch space rewritten on every evaluation (positions
    and velocities set once per evaluation); they carry no information between evaluations, so there is nothing to
    reset.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        plant_context: Context | None = None,
        gains: FLGains | None = None,
        mode: ControlMode = ControlMode.COMPUTED_TORQUE,
        saturate: bool = True,
    ) -> None:
        super().__init__()
        o = "FeedbackLinearizationLaw"
        n = v.check_plant(plant, fully_actuated=True)
        B = actuation_permutation(plant).T
        mode = v.choice(o, "mode", mode, ControlMode)
        gains = FLGains() if gains is None else v.instance(o, "gains", gains, FLGains)
        self._kp, self._kd = gains.as_arrays(n)
        self._gains, self._mode, self._n = gains, mode, n
        self._plant = plant
        if plant_context is None:
            self._plant_context = plant.CreateDefaultContext()
        else:
            plant.ValidateContext(plant_context)
            self._plant_context = plant_context.Clone()
        self._forces = MultibodyForces_[float](plant)
        self._dof_of_actuator = np.argmax(B, axis=0)  # actuation[a] = tau[dof_of_actuator[a]]
        self._actuator_of_dof = np.argmax(B, axis=1)  # tau[j] = actuation[actuator_of_dof[j]]
        self._identity = bool(np.array_equal(self._dof_of_actuator, np.arange(n)))  # actuator order = dof order
        self._scratch = np.zeros(n)
        self._limit = effort_limits(plant)  # actuator order
        self._saturate = v.boolean(o, "saturate", saturate)
        self._pd_inertia = np.diag(plant.CalcMassMatrix(self._plant_context)).copy()

        self._estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._desired_state = self.DeclareVectorInputPort("desired_state", 3 * n)
        self._correction = self.DeclareVectorInputPort("correction", n)
        feedback_tickets = {self._estimated_state.ticket(), self._desired_state.ticket()}
        all_tickets = feedback_tickets | {self._correction.ticket()}
        self._u_cache = self.DeclareCacheEntry(
            "commanded acceleration u",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(n)).Clone, calc=self._calc_u_cache),
            feedback_tickets,
        )
        self._tau_cache = self.DeclareCacheEntry(
            "saturated actuation and saturation flag",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(2 * n + 1)).Clone, calc=self._calc_tau_cache),
            all_tickets | {self._u_cache.ticket()},
        )
        self._actuation = self.DeclareVectorOutputPort(
            "actuation", n, self._calc_actuation, prerequisites_of_calc={self._tau_cache.ticket()})
        self._generalized_force = self.DeclareVectorOutputPort(
            "generalized_force", n, self._calc_generalized_force, prerequisites_of_calc={self._tau_cache.ticket()})
        self._commanded_acceleration = self.DeclareVectorOutputPort(
            "commanded_acceleration", n, self._calc_commanded_acceleration,
            prerequisites_of_calc={self._u_cache.ticket()})
        self._saturated = self.DeclareVectorOutputPort(
            "saturated", 1, self._calc_saturated, prerequisites_of_calc={self._tau_cache.ticket()})
        self._requested_force = self.DeclareVectorOutputPort(
            "requested_force", n, self._calc_requested_force, prerequisites_of_calc={self._tau_cache.ticket()})

    # ------------------------------------------------------------------ properties and ports
    @property
    def gains(self) -> FLGains:
        """The outer-loop gains."""
        return self._gains

    @property
    def mode(self) -> ControlMode:
        """``"computed_torque"`` or ``"pd"``."""
        return self._mode

    def get_estimated_state_input_port(self):
        """Input port ``estimated_state`` (2n)."""
        return self._estimated_state

    def get_desired_state_input_port(self):
        """Input port ``desired_state`` (3n)."""
        return self._desired_state

    def get_correction_input_port(self):
        """Input port ``correction`` (n)."""
        return self._correction

    def get_actuation_output_port(self):
        """Output port ``actuation`` (n), actuator order, clipped."""
        return self._actuation

    def get_generalized_force_output_port(self):
        """Output port ``generalized_force`` (n): the clipped τ in generalized-velocity order."""
        return self._generalized_force

    def get_requested_force_output_port(self):
        """Output port ``requested_force`` (n): τ before clipping, generalized-velocity order."""
        return self._requested_force

    def get_commanded_acceleration_output_port(self):
        """Output port ``commanded_acceleration`` (n): u."""
        return self._commanded_acceleration

    @property
    def nominal_plant(self) -> MultibodyPlant:
        """The nominal plant the control law uses."""
        return self._plant

    def nominal_context(self) -> Context:
        """A copy of the controller's nominal plant context (its parameters are the nominal model)."""
        return self._plant_context.Clone()

    @property
    def effort_limits(self) -> np.ndarray:
        """``(n,)`` effort limits in actuator order [N·m] (inf = unlimited)."""
        return self._limit.copy()

    def get_saturated_output_port(self):
        """Output port ``saturated`` (1)."""
        return self._saturated

    # ------------------------------------------------------------------ computation
    def _calc_u_cache(self, context: Context, value: AbstractValue) -> None:
        n = self._n
        x = self._estimated_state.Eval(context)
        d = self._desired_state.Eval(context)
        u = value.get_mutable_value()
        velocity_error = self._scratch
        np.subtract(d[:n], x[:n], out=u)
        u *= self._kp
        np.subtract(d[n:2 * n], x[n:], out=velocity_error)
        velocity_error *= self._kd
        u += velocity_error
        u += d[2 * n:]

    def _calc_tau_cache(self, context: Context, value: AbstractValue) -> None:
        n = self._n
        x = self._estimated_state.Eval(context)
        u = self._u_cache.Eval(context)
        plant, pc = self._plant, self._plant_context
        if self._mode == ControlMode.COMPUTED_TORQUE:
            plant.SetPositionsAndVelocities(pc, x)
            plant.CalcForceElementsContribution(pc, self._forces)
            tau = plant.CalcInverseDynamics(pc, u, self._forces)
        else:
            d = self._desired_state.Eval(context)
            plant.SetPositions(pc, x[:n])
            tau = self._pd_inertia * (u - d[2 * n:]) - plant.CalcGravityGeneralizedForces(pc)
        tau += self._correction.Eval(context)
        out = value.get_mutable_value()
        out[n + 1:] = tau
        actuation = tau if self._identity else tau[self._dof_of_actuator]
        saturate_into(out, actuation, self._limit, self._saturate)

    def _calc_actuation(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tau_cache.Eval(context)[: self._n])

    def _calc_generalized_force(self, context: Context, output: BasicVector) -> None:
        actuation = self._tau_cache.Eval(context)[: self._n]
        output.SetFromVector(actuation if self._identity else actuation[self._actuator_of_dof])

    def _calc_commanded_acceleration(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._u_cache.Eval(context))

    def _calc_saturated(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tau_cache.Eval(context)[self._n:self._n + 1])

    def _calc_requested_force(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tau_cache.Eval(context)[self._n + 1:])
