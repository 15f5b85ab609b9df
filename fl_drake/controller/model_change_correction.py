"""The torque a computed-torque law misses when its model changes at a known time: how the oracle learns of a payload.

:class:`ModelChangeCorrection` outputs, as a correction ``ε`` added to ``τ = M̂u + n̂ + ε`` of a law on the *before*
model, ::

    ε(t) = 0                                       for t < t_c,
    ε(t) = ID_after(q, q̇, u) − ID_before(q, q̇, u)  = ΔM(q) u + Δn(q, q̇)   for t >= t_c,

so the law becomes exactly computed torque on the *after* model from ``t_c`` on (``ID`` = inverse dynamics with
every force element, :meth:`MultibodyPlant.CalcInverseDynamics` after ``CalcForceElementsContribution``). The
tracking builder wires it as the oracle's correction when a payload attaches (:class:`~fl_drake.Payload`).
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.multibody.tree import MultibodyForces_
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from fl_drake import _validation as v
from fl_drake.residual.step_records import step_index

__all__ = ["ModelChangeCorrection"]


class ModelChangeCorrection(LeafSystem):
    """``ε = ID_after − ID_before`` at the estimated state and command from ``change_time_s`` on (see the module).

    Ports
    -----
    input ``estimated_state`` : (2n,)
        ``(q, q̇)`` [rad, rad/s].
    input ``commanded_acceleration`` : (n,)
        The law's ``u`` [rad/s²].
    output ``correction`` : (n,)
        ε [N·m]; direct feedthrough of both inputs (and time).

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized plant (``nq = nv = n``) of both models.
    before, after : Context
        Contexts of ``plant`` with the parameters before and after the change (cloned, never mutated).
    change_time_s : float
        ``t_c`` [s], >= 0; a tick within 1e-6 periods of it counts as after.
    period_s : float
        Control period Tc [s] (for the tick test), > 0.

    Notes
    -----
    Performance cache: the two cloned contexts and a ``MultibodyForces`` buffer are scratch space (positions and
    velocities set per evaluation); they carry no information between evaluations.
    """

    def __init__(self, plant: MultibodyPlant, before: Context, after: Context, change_time_s: float,
                 period_s: float) -> None:
        super().__init__()
        o = "ModelChangeCorrection"
        n = v.check_plant(plant)
        plant.ValidateContext(before)
        plant.ValidateContext(after)
        self._plant, self._n = plant, n
        self._contexts = (before.Clone(), after.Clone())
        self._forces = MultibodyForces_[float](plant)
        self._period = v.positive(o, "period_s", period_s, unit="s")
        self._change_step = step_index(v.positive(o, "change_time_s", change_time_s, allow_zero=True, unit="s"),
                                       self._period)
        self._estimated_state = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._commanded_acceleration = self.DeclareVectorInputPort("commanded_acceleration", n)
        self._correction = self.DeclareVectorOutputPort(
            "correction", n, self._calc_correction,
            prerequisites_of_calc={self.time_ticket(), self._estimated_state.ticket(),
                                   self._commanded_acceleration.ticket()})

    def get_estimated_state_input_port(self):
        """Input port ``estimated_state`` (2n)."""
        return self._estimated_state

    def get_commanded_acceleration_input_port(self):
        """Input port ``commanded_acceleration`` (n)."""
        return self._commanded_acceleration

    def get_correction_output_port(self):
        """Output port ``correction`` (n)."""
        return self._correction

    def _inverse_dynamics(self, context: Context, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        self._plant.SetPositionsAndVelocities(context, x)
        self._plant.CalcForceElementsContribution(context, self._forces)
        return self._plant.CalcInverseDynamics(context, u, self._forces)

    def _calc_correction(self, context: Context, output: BasicVector) -> None:
        if step_index(context.get_time(), self._period) < self._change_step:
            output.SetFromVector(np.zeros(self._n))
            return
        x = self._estimated_state.Eval(context)
        u = self._commanded_acceleration.Eval(context)
        before, after = self._contexts
        output.SetFromVector(self._inverse_dynamics(after, x, u) - self._inverse_dynamics(before, x, u))
