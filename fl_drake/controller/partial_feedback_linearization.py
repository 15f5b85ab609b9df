"""Collocated partial feedback linearization (PFL) of an underactuated plant, with a learned actuated residual ε_a.

For a plant with n velocities of which m < n are actuated (rows of the actuation matrix B with a nonzero entry),
partition q = (q_a, q_u) and the nominal M̂, n̂ accordingly. The collocated PFL torque on the actuated joints is ::

    τ_a = (M̂_aa − M̂_au M̂_uu⁻¹ M̂_ua) u + n̂_a − M̂_au M̂_uu⁻¹ n̂_u + ε_a  =  M̄ u + n̄ + ε_a,

which makes q̈_a = u when the model is exact and ε_a = 0. The actuator command is B_a⁻¹ τ_a (B_a = the actuated
rows of B), clipped to the actuators' effort limits. n̂ = C(q, v) v − τ_g(q) + joint damping (all force elements).
M̄ and n̄ come from :func:`fl_drake.residual.formulas.collocated_terms` on the plant's M and inverse-dynamics bias; the
closed-form model (:meth:`fl_drake.planning.PendubotDynamics.reduced_actuated_terms`) computes the same terms
symbolically, and the tests check that the two agree. Which joints are actuated is read from the plant's actuation
matrix, so one law serves the Pendubot (shoulder actuated, ``add_pendubot(plant, params)``) and the acrobot (elbow
actuated, ``add_pendubot(plant, params, actuated_joint=1)``, i.e. ``PendubotDynamics(..., actuated_joint=1)``) alike.
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem, ValueProducer

from fl_drake.residual.reduced_model import ReducedActuatedModel

__all__ = ["CollocatedPFLController"]


class CollocatedPFLController(LeafSystem):
    """τ_a = M̄(q) u + n̄(q, q̇) + ε_a on the nominal model, saturated at the effort limits.

    Direct feedthrough, no memory: the actuation at t_k is computed from the estimate at t_k (the sensing chain's
    timing design), so a discrete plant at the same period applies it over [t_k, t_{k+1}).

    Parameters
    ----------
    plant : MultibodyPlant
        The controller's own finalized *nominal* plant (not the simulated one); nq == nv.
    context : Context, optional
        A context of ``plant`` carrying the nominal parameters (e.g. perturbed); it is cloned. Default context
        otherwise.
    torque_limit : sequence of float, optional
        Per-actuator limit [N·m] (> 0); default: the actuators' effort limits.

    Notes
    -----
    Ports (n = nv, m = number of actuators):

    * input ``estimated_state`` (2n,): (q, q̇) [rad, rad/s];
    * input ``acceleration_command`` (m,): u, the desired q̈_a [rad/s²];
    * input ``residual`` (m,): ε_a [N·m] (connect a zero source to disable);
    * output ``actuation`` (m,): saturated actuator command for ``plant.get_actuation_input_port()`` [N·m];
    * output ``saturated`` (1,): 1.0 when any actuator hit its limit, else 0.0.

    The cloned nominal context is a performance cache (its state is overwritten at every evaluation); it holds no
    memory between evaluations.
    """

    def __init__(
        self,
        plant: MultibodyPlant,
        context: Context | None = None,
        torque_limit: tuple[float, ...] | list[float] | np.ndarray | None = None,
    ) -> None:
        super().__init__()
        self._model = ReducedActuatedModel(plant, context)
        self._actuated, self._passive = self._model.actuated, self._model.passive
        self._Ba_inv = np.linalg.inv(self._model.actuated_rows_of_B)
        B = plant.MakeActuationMatrix()
        n, m = plant.num_velocities(), B.shape[1]
        self._n, self._m = n, m
        if torque_limit is None:
            limits = np.array([plant.get_joint_actuator(i).effort_limit() for i in plant.GetJointActuatorIndices()])
        else:
            limits = np.asarray(torque_limit, dtype=float).ravel()
            if limits.shape != (m,) or not np.all(limits > 0):
                raise ValueError(f"torque_limit: expected {m} values > 0, received {torque_limit!r}")
        self._limits = limits
        self._state_port = self.DeclareVectorInputPort("estimated_state", 2 * n)
        self._u_port = self.DeclareVectorInputPort("acceleration_command", m)
        self._eps_port = self.DeclareVectorInputPort("residual", m)
        prereqs = {self.input_port_ticket(p.get_index()) for p in (self._state_port, self._u_port, self._eps_port)}
        # The unclipped actuator command, computed once per input change and read by both outputs.
        self._command_cache = self.DeclareCacheEntry(
            "unclipped actuator command", ValueProducer(allocate=AbstractValue.Make(np.zeros(m)).Clone,
                                                        calc=self._calc_command), prereqs)
        prereqs = {self._command_cache.ticket()}
        self._actuation_port = self.DeclareVectorOutputPort(
            "actuation", m, self._calc_actuation, prerequisites_of_calc=prereqs
        )
        self._saturated_port = self.DeclareVectorOutputPort(
            "saturated", 1, self._calc_saturated, prerequisites_of_calc=prereqs
        )

    def reduced_terms(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(M̄, n̄) of the nominal model: shapes (m, m) [kg·m²] and (m,) [N·m].

        Parameters
        ----------
        x : numpy.ndarray
            State (q, q̇), (2n,).
        """
        return self._model.terms(x)

    def unsaturated_torque(self, x: np.ndarray, u: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """Joint torque τ_a = M̄ u + n̄ + ε_a before saturation, (m,) [N·m].

        Parameters
        ----------
        x : numpy.ndarray
            State (q, q̇), (2n,).
        u : numpy.ndarray
            Acceleration command (m,) [rad/s²].
        residual : numpy.ndarray
            ε_a (m,) [N·m].
        """
        M_bar, n_bar = self.reduced_terms(x)
        return M_bar @ np.asarray(u, dtype=float).ravel() + n_bar + np.asarray(residual, dtype=float).ravel()

    def _calc_command(self, context: Context, value: AbstractValue) -> None:
        tau = self.unsaturated_torque(
            self._state_port.Eval(context), self._u_port.Eval(context), self._eps_port.Eval(context)
        )
        value.set_value(self._Ba_inv @ tau)

    def _command(self, context: Context) -> np.ndarray:
        return self._command_cache.Eval(context)

    def _calc_actuation(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(np.clip(self._command(context), -self._limits, self._limits))

    def _calc_saturated(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector([float(np.any(np.abs(self._command(context)) > self._limits))])

    @property
    def actuated_indices(self) -> np.ndarray:
        """Velocity indices of the actuated joints, (m,)."""
        return self._actuated.copy()

    @property
    def passive_indices(self) -> np.ndarray:
        """Velocity indices of the passive joints, (n − m,)."""
        return self._passive.copy()

    @property
    def torque_limits(self) -> np.ndarray:
        """Per-actuator saturation limits, (m,) [N·m]."""
        return self._limits.copy()

    def get_estimated_state_input_port(self):
        """Input ``estimated_state`` (2n,)."""
        return self._state_port

    def get_acceleration_command_input_port(self):
        """Input ``acceleration_command`` (m,)."""
        return self._u_port

    def get_residual_input_port(self):
        """Input ``residual`` (m,)."""
        return self._eps_port

    def get_actuation_output_port(self):
        """Output ``actuation`` (m,)."""
        return self._actuation_port

    def get_saturated_output_port(self):
        """Output ``saturated`` (1,)."""
        return self._saturated_port
