"""Training pairs for learned feedback linearization: ``Y = M̂(q)(u − q̈) + ε`` from the command that actually acted.

Paper, eq. (10) (:func:`fl_drake.residual.formulas.torque_residual`): under ``τ = M̂u + n̂ + ε`` a plant ``M q̈ + n = τ``
satisfies ``M̂(q)(u − q̈) + ε = ΔM(q) q̈ + Δn(q, q̇)``: the left side is computable a posteriori from the measured
acceleration and the command, the right side is the torque the nominal model misses. The identity holds only if
``u`` and ``ε`` are the ones that produced the torque acting over the step whose acceleration ``q̈`` is measured.

**Pairing over the estimator's window.** The estimator's ``q̈`` of the sample's step is a weighted average of the
accelerations the plant realised step by step, ``q̈ = Σ_j w_j a_j`` (weights summing to 1, from
:func:`fl_drake.config.sensing.acceleration_average_weights`: ``w = (1,)`` for central differences, a bump over
``w − 2`` steps for a Savitzky–Golay window of length w). Each ``a_j`` is paired exactly, at its own state, with the
``u_j`` and ``ε_j`` that produced it: ``Y_j = M̂(q_j)(u_j − a_j) + ε_j = Δτ_j``. Averaged with the same weights, and
with ``M̂`` taken at the sample's ``q`` (the window spans a few ms, over which M̂ barely changes), the target is ::

    Y = M̂(q)(ū − q̈) + ε̄ = Σ_j w_j Y_j ≈ Σ_j w_j Δτ_j,     ū = Σ_j w_j u_j,  ε̄ = Σ_j w_j ε_j,

the same weighted average of the commands and corrections that acted over the window (``acceleration_weights``),
not those of the centre step alone: while ε is being learned it changes quickly, and pairing the smoothed q̈ with
one step's ε was inconsistent (measured: 20-bit encoder with friction, a 21-sample window and GP noise 1e-4 gave
nominal/learned ≈ 1 with the one-step pair, 58-283 with the averaged one; see :class:`fl_drake.config.SensingConfig`).
The input's acceleration block stays the command ``u`` of the sample's own step (``acceleration_input =
"commanded"``): the queries are at the commands of single steps, and data at the window average ``ū`` instead
measured 2-4× worse. With central differences the averaged and the one-step pair coincide.

**Timing.** The records, the window averages and the ports are those of
:class:`~fl_drake.residual.torque_residual_target_base.TorqueResidualTargetBase` (re-exported here, with
:class:`ResidualTargetConfig`). :class:`TorqueResidualTarget` updates in the *unrestricted* phase, from the same
context as a discrete plant's own update at ``t_k`` (Drake applies every unrestricted update of a tick together,
before the discrete updates), and pairs the sample of step ``k − lag``; a learner updating in the discrete phase of
``t_k`` reads that pair and the query of step k. (:class:`~fl_drake.residual.TorqueResidualSampler` updates in the
discrete phase instead, after the plant's step: see its module.)

``lag`` includes a stated measurement delay (the sample of tick k is then of the physical step ``k − lag``).
"""

from __future__ import annotations

from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import Context, State

from fl_drake import _validation as v
from fl_drake.residual.step_records import step_index
from fl_drake.residual.torque_residual_target_base import ResidualTargetConfig, TorqueResidualTargetBase

__all__ = ["ResidualTargetConfig", "TorqueResidualTarget", "TorqueResidualTargetBase"]


class TorqueResidualTarget(TorqueResidualTargetBase):
    """GP training pair ``X = (q, q̇, q̈ or u)``, ``Y = M̂(q)(ū − q̈) + ε̄`` of step ``k − lag``, and the query.

    Ports
    -----
    input ``sample`` : (3n,)
        The estimator's a-posteriori ``(q, q̇, q̈)`` of step ``k − lag`` [rad, rad/s, rad/s²].
    input ``sample_valid`` : (1,)
        > 0.5 when ``sample`` is valid.
    inputs ``applied_state``, ``applied_acceleration``, ``applied_correction``, ``requested_force``
        See :class:`TorqueResidualTargetBase`; the step counts as saturated when some joint of ``requested_force``
        exceeds the nominal plant's effort limit.
    outputs ``training_pair`` (4n + 1); ``training_input`` (3n), ``training_target`` (n), ``training_valid`` (1);
    ``query`` (3n)
        X, Y [N·m], 1.0 if the sample and every record it needs are valid (and, with ``skip_saturated``,
        unclipped), and ``(q̂_k, q̂̇_k, u_k)``: held, see the module docstring.

    A pair whose records are incomplete is held as zeros with ``training_valid = 0``.

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant (``nq = nv = n``).
    plant_context : Context, optional
        Context holding the nominal parameters (cloned, never mutated); default: the plant's default context.
    config : ResidualTargetConfig, optional
        Period, lag, pairing and input choices; ``ResidualTargetConfig()`` by default.
    packed_applied : bool
        One input ``applied`` (5n) instead of the four ``applied_*`` / ``requested_force`` ports (keyword).
    """

    def __init__(self, plant: MultibodyPlant, plant_context: Context | None = None,
                 config: ResidualTargetConfig | None = None, *, packed_applied: bool = False) -> None:
        config = ResidualTargetConfig() if config is None else v.instance("TorqueResidualTarget", "config", config,
                                                                          ResidualTargetConfig)
        super().__init__(plant, plant_context, config, packed_applied=packed_applied)
        self._sample = self.DeclareVectorInputPort("sample", 3 * self._n)
        self._sample_valid = self.DeclareVectorInputPort("sample_valid", 1)
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period_s, 0.0, self._update)

    def get_sample_input_port(self):
        """Input port ``sample`` (3n)."""
        return self._sample

    def get_sample_valid_input_port(self):
        """Input port ``sample_valid`` (1)."""
        return self._sample_valid

    def _update(self, context: Context, state: State) -> None:
        self.record_and_pair(context, state.get_mutable_discrete_state(),
                             step_index(context.get_time(), self._config.period_s),
                             lambda: self._sample.Eval(context), self._sample_valid.Eval(context)[0] > 0.5)
