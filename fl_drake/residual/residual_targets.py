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

**Timing.** :class:`TorqueResidualTarget` updates in the *unrestricted* phase of every tick ``t_k = k Tc``, from the
same context as a discrete plant's own update at ``t_k`` (Drake applies every unrestricted update of a tick together,
before the discrete updates). That update stores the record of step k -- what the controller applied at ``t_k``:
its state estimate ``(q̂, q̂̇)``, ``u``, the ``ε`` it added, and whether the requested torque exceeded the effort
limits -- and holds the pair of step ``k − lag``: the estimator's a-posteriori sample of that step (read at ``t_k``)
with the records of the steps ``k − lag − m … k − lag + m``, looked up by their step index (a missing record -- the
first ticks, a time jump -- is simply not found, and the pair is held invalid). A learner updating in the discrete
phase of ``t_k`` therefore adds the pair of step ``k − lag``; a reader at any time in ``[t_k, t_{k+1})`` after the
update sees the same held pair. ``lag`` includes a stated measurement delay (the sample of tick k is then of the
physical step ``k − lag``).

**The inertia error** (``inertia_memory_s > 0``, the default through
:class:`~fl_drake.config.ResidualLearningConfig`). The identity says more than the GP can use: ``Y = ΔM(q) q̈ + Δn``
is linear in the acceleration, with the inertia error ``ΔM`` as slope, while the GP sees the accelerations of its
0.2-s window only along the trajectory and cannot resolve that slope. Measured on the iiwa (20 % mismatch, seed 0,
a 2-kg payload 8 cm off the flange axis at 10 s): the payload multiplies the wrist's inertia by 9 (joint 6) and 22
(joint 7), the learning loop's gain ``M⁻¹ΔM`` reaches 0.96, the GP's prediction at the query was 30-48 N·m wrong
for a second (its samples were right: ``Y`` matched the true residual to 1e-10 before the change), and the final
period ended 6× its pre-change error, joint 7 at 156×. :class:`InertiaErrorEstimate` estimates a symmetric
``ΔM̂`` over the recent samples from the second differences ``Δ²Y = ΔM̂ Δ²q̈`` (which cancel the smooth ``Δn`` along
the trajectory); the target then pairs ``Y − ΔM̂ q̈`` (what the GP is left to learn) and outputs ``ΔM̂``
(``inertia_correction``), which the learner adds as ``ΔM̂ u`` to its prediction at the query
(:class:`~fl_drake.residual.GaussianProcessResidualLearner`). In steady tracking (second differences of q̈ around
1e-4 rad/s²) the ridge keeps ``ΔM̂ ≈ 0``: the plain pairing (ideal-sensing ratios nominal / learned within 1.4 %
of the plain ones on seeds 0 and 1).

**Cost per tick** (the update runs every period): one O(1) record write into the
:class:`~fl_drake.residual.step_records.StepRecords` ring, one ``(2, depth) @ (depth, record)`` product of a
per-phase weight table with the ring (:meth:`StepRecords.phase_table`: the window averages ``(ū, ε̄)`` and the
window's saturation count), then ``M̂(q)`` and :func:`~fl_drake.residual.formulas.torque_residual`.
"""

from __future__ import annotations

import numpy as np
from pydrake.multibody.plant import MultibodyPlant
from pydrake.systems.framework import BasicVector, Context, LeafSystem, State

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, StateSource
from fl_drake.residual._lag_search import LagSearch
from fl_drake.residual._residual_records import generalized_effort_limits, window_records
from fl_drake.residual.formulas import torque_residual
from fl_drake.residual.inertia_error_estimate import InertiaErrorEstimate
from fl_drake.residual.step_records import StepRecords, step_index
from fl_drake.residual.torque_pairing import TorquePairingConfig

__all__ = ["RESTART", "RESTART_AND_ADD", "TorqueResidualTarget"]

RESTART = -1.0
"""``valid`` flag of a held pair that only tells the learner to forget every earlier pair (the lag changed)."""
RESTART_AND_ADD = 2.0
"""``valid`` flag of a valid pair that starts a new dataset: forget every earlier pair, then add this one."""


class TorqueResidualTarget(LeafSystem):
    """GP training pair ``X = (q, q̇, q̈ or u)``, ``Y = M̂(q)(ū − q̈) + ε̄`` of step ``k − lag``, held.

    Ports
    -----
    input ``sample`` : (3n,)
        The estimator's a-posteriori ``(q, q̇, q̈)`` of step ``k − lag`` [rad, rad/s, rad/s²].
    input ``sample_valid`` : (1,)
        > 0.5 when ``sample`` is valid.
    input ``applied`` : (5n,)
        What the controller used at this step, stacked: ``[applied_state (q̂, q̂̇) 2n [rad, rad/s], u n [rad/s²],
        ε n [N·m], requested n [N·m]]`` (e.g. a ``Multiplexer`` of the four signals); the step counts as saturated
        when some joint of the requested torque (before clipping) exceeds the nominal plant's effort limit.
    output ``training_pair`` : (4n + 1,)
        The held ``[X (3n), Y (n) [N·m], valid (1)]`` of step ``k − lag`` (a state output port: no direct
        feedthrough, no Python on the read path); ``valid = 1.0`` if the sample and every record it needs are
        valid (and, with ``skip_saturated``, unclipped). An invalid pair is held as zeros.
        When the lag search changes the lag, the pair of that tick carries the flag :data:`RESTART_AND_ADD`
        (2.0, if valid) or :data:`RESTART` (−1.0): the pairs before it were formed with the wrong torques, and
        :class:`~fl_drake.residual.GaussianProcessResidualLearner` forgets them (``valid > 0.5`` still reads as
        "a pair to add").
    output ``estimated_delay`` : (1,)
        The extra lag d in use × Tc [s]: the pairs are of step ``k − lag − d`` (0 when ``max_extra_lag = 0``).

    Discrete state: the records (a :class:`~fl_drake.residual.step_records.StepRecords` ring of the fields
    ``state`` 2n, ``u`` n, ``eps`` n, ``saturated`` 1, ``tau`` n (requested torque), ``depth = lag + m + 1``,
    plus ``max_extra_lag + 1`` when searching), the pair and, with ``max_extra_lag > 0``, the lag search
    (:mod:`fl_drake.residual._lag_search`: the extra lag in use and its statistics, updated every tick with a
    valid sample, restarted by an invalid one). See the module docstring for the timing and the cost per tick.

    Parameters
    ----------
    plant : MultibodyPlant
        Finalized nominal plant (``nq = nv = n``).
    plant_context : Context, optional
        Context holding the nominal parameters (cloned, never mutated); default: the plant's default context.
    config : TorquePairingConfig, optional
        Period, lag, window and pairing choices; ``TorquePairingConfig()`` by default.

    Notes
    -----
    Performance cache: the cloned nominal context is scratch space (positions set per pair), and so is the work
    buffer of the window product (overwritten before every read).
    """

    def __init__(self, plant: MultibodyPlant, plant_context: Context | None = None,
                 config: TorquePairingConfig | None = None) -> None:
        super().__init__()
        o = type(self).__name__
        config = TorquePairingConfig() if config is None else v.instance(o, "config", config, TorquePairingConfig)
        n = v.check_plant(plant)
        self._config, self._n, self._plant = config, n, plant
        if plant_context is None:
            self._plant_context = plant.CreateDefaultContext()
        else:
            plant.ValidateContext(plant_context)
            self._plant_context = plant_context.Clone()
        self._records, self._tables = window_records(n, config.lag, config.acceleration_weights, config.max_extra_lag)
        records = self._records  # self._tables: (max_extra_lag + 1, depth, 2, depth), see window_records
        self._combined = np.zeros((self._tables.shape[2], records.record_size))
        self._state_cols, self._u_cols = records.columns("state"), records.columns("u")
        self._eps_cols, self._sat_col = records.columns("eps"), records.columns("saturated").start
        self._tau_cols = records.columns("tau")
        self._applied_cols = slice(0, self._eps_cols.stop)  # state, u, eps: the first 4n columns, as in ``applied``
        self._query_cols = slice(self._state_cols.start, self._u_cols.stop)  # (q̂, q̂̇, u): one copy
        self._limits = generalized_effort_limits(plant)
        self._limited = bool(np.isfinite(self._limits).any())
        self._from_applied = config.state_source == StateSource.APPLIED
        self._measured = config.acceleration_input == AccelerationInput.MEASURED
        self._skip = config.skip_saturated
        self._lag, self._depth, self._record_size = config.lag, records.depth, records.record_size
        self._half = 0 if config.acceleration_weights is None else len(config.acceleration_weights) // 2
        self._records_index = self.DeclareDiscreteState(records.initial())
        self._pair_index = self.DeclareDiscreteState(np.zeros(4 * n + 1))
        self._sample = self.DeclareVectorInputPort("sample", 3 * n)
        self._sample_valid = self.DeclareVectorInputPort("sample_valid", 1)
        self._applied = self.DeclareVectorInputPort("applied", 5 * n)
        self._training_pair = self.DeclareStateOutputPort("training_pair", self._pair_index)
        self._search = None
        if config.max_extra_lag:
            self._search = LagSearch(n, config.max_extra_lag, config.period_s, config.lag_memory_s, config.lag_margin)
            self._search_index = self.DeclareDiscreteState(self._search.initial())
            # per phase, the window-average rows of every pairing lag: (depth, D + 2, depth), contiguous
            self._torque_tables = np.ascontiguousarray(self._tables[:, :, 0, :].transpose(1, 0, 2))
        self._estimated_delay = self.DeclareVectorOutputPort(
            "estimated_delay", 1, self._calc_estimated_delay, prerequisites_of_calc={self.xd_ticket()})
        self._inertia = None
        if config.inertia_memory_s > 0.0:
            self._inertia = InertiaErrorEstimate(n, config.period_s, config.inertia_memory_s,
                                                 config.inertia_excitation)
            self._inertia_index = self.DeclareDiscreteState(self._inertia.initial())
            self._inertia_correction = self.DeclareVectorOutputPort(
                "inertia_correction", n * n, self._calc_inertia_correction,
                prerequisites_of_calc={self.discrete_state_ticket(self._inertia_index)})
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period_s, 0.0, self._update)

    @property
    def config(self) -> TorquePairingConfig:
        """The pairing configuration."""
        return self._config

    @property
    def records(self) -> StepRecords:
        """The record layout (the records' discrete-state group)."""
        return self._records

    def get_sample_input_port(self):
        """Input port ``sample`` (3n): ``(q, q̇, q̈)`` of step ``k − lag`` [rad, rad/s, rad/s²]."""
        return self._sample

    def get_sample_valid_input_port(self):
        """Input port ``sample_valid`` (1): > 0.5 when ``sample`` is valid."""
        return self._sample_valid

    def get_applied_input_port(self):
        """Input port ``applied`` (5n): ``[applied_state 2n, u n, ε n, requested n]`` of this step."""
        return self._applied

    def get_training_pair_output_port(self):
        """Output port ``training_pair`` (4n + 1): ``[X 3n, Y n, valid 1]`` of step ``k − lag``, held state."""
        return self._training_pair

    @property
    def estimates_inertia(self) -> bool:
        """Whether the inertia-error estimate is on (``config.inertia_memory_s > 0``; port ``inertia_correction``)."""
        return self._inertia is not None

    def get_inertia_correction_output_port(self):
        """Output port ``inertia_correction`` (n², row-major) [kg·m²]: ``ΔM̂``; raises ``RuntimeError`` when off."""
        if self._inertia is None:
            raise RuntimeError("inertia_correction is not declared: the pairing's inertia_memory_s is 0")
        return self._inertia_correction

    def inertia_error(self, context: Context) -> np.ndarray:
        """``(n, n)`` ``ΔM̂`` in ``context`` (zeros when the estimate is off).

        Parameters
        ----------
        context : Context
            This system's context.
        """
        if self._inertia is None:
            return np.zeros((self._n, self._n))
        return self._inertia.theta(context.get_discrete_state(self._inertia_index).get_value()).copy()

    def _calc_inertia_correction(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(context.get_discrete_state(self._inertia_index).get_value()[self._inertia._theta])

    def get_estimated_delay_output_port(self):
        """Output port ``estimated_delay`` (1) [s]: the extra lag in use × Tc (0 without a search)."""
        return self._estimated_delay

    def extra_lag(self, context: Context) -> int:
        """The extra pairing lag in use in ``context`` [periods] (0 without a search).

        Parameters
        ----------
        context : Context
            This system's context.
        """
        if self._search is None:
            return 0
        return LagSearch.lag(context.get_discrete_state(self._search_index).get_value())

    def _calc_estimated_delay(self, context: Context, output: BasicVector) -> None:
        output.SetAtIndex(0, self.extra_lag(context) * self._config.period_s)

    def _search_step(self, context: Context, discrete, records: np.ndarray, k: int, count: int) -> tuple[int, bool]:
        """Add this step's sample to the lag search; the extra lag to pair with, and whether it just changed."""
        search = discrete.get_mutable_value(self._search_index)
        if count < self._depth or not self._sample_valid.Eval(context)[0] > 0.5:
            self._search.restart(search)
            return None, False
        rows = records[2:].reshape(self._depth, self._record_size)
        # the window average of the torque for the pairing lags lag + d, d = 0 … D + 1, weighted as the sample's q̈
        tau = self._torque_tables[k % self._depth] @ rows[:, self._tau_cols]
        n = self._n
        switched = self._search.update(search, self._sample.Eval(context)[2 * n:3 * n], tau[:-1] - tau[1:])
        return (LagSearch.lag(search) if LagSearch.trusted(search) else None), switched

    def _update(self, context: Context, state: State) -> None:
        """Store the record of step k and hold the pair of step ``k − lag``: the unrestricted update at ``t_k``.

        Drake initialises an update's state with the current one, so only the header, one record row and the pair
        are written (an update at a step already stored -- time did not advance -- changes nothing).
        """
        discrete = state.get_mutable_discrete_state()
        records = discrete.get_mutable_value(self._records_index)  # Drake's copy of the current records
        k = step_index(context.get_time(), self._config.period_s)
        if records[1] > 0.5 and records[0] == k:
            return
        n, depth = self._n, self._depth
        # StepRecords.advance, inlined: the hot path of every tick
        count = min(int(records[1] + 0.5) + 1, depth) if records[1] > 0.5 and records[0] == k - 1 else 1
        records[0], records[1] = k, count
        offset = 2 + (k % depth) * self._record_size
        row = records[offset: offset + self._record_size]
        applied = self._applied.Eval(context)
        row[self._applied_cols] = applied[:4 * n]
        if self._limited:
            row[self._sat_col] = (np.abs(applied[4 * n:]) > self._limits).any()
        row[self._tau_cols] = applied[4 * n:]
        extra, switched = (0, False) if self._search is None else self._search_step(context, discrete, records, k,
                                                                                    count)
        pair = discrete.get_mutable_value(self._pair_index)
        if (extra is None or count < self._lag + extra + self._half + 1 or not self._sample_valid.Eval(context)[0] > 0.5
                or not self._pair(context, records, k, pair, extra)):
            pair[:] = 0.0
            if self._inertia is not None:
                estimate = discrete.get_mutable_value(self._inertia_index)
                if switched:
                    estimate[:] = self._inertia.initial()
                else:
                    self._inertia.restart(estimate)
        elif self._inertia is not None:  # Y − ΔM̂ q̈: what the GP is left to learn (module docstring)
            estimate = discrete.get_mutable_value(self._inertia_index)
            if switched:  # the earlier pairs were formed with another lag: so was the estimate
                estimate[:] = self._inertia.initial()
            y, qddot = pair[3 * n:4 * n], self._sample.Eval(context)[2 * n:3 * n]
            if self._inertia.update(estimate, k - self._lag - extra, y.copy(), qddot, self._mass):
                switched = True  # the GP's earlier targets were formed with another ΔM̂
            y -= self._inertia.theta(estimate) @ qddot
        if switched:  # the pairs before this one were formed with another lag: the learner forgets them
            pair[4 * n] = RESTART_AND_ADD if pair[4 * n] > 0.5 else RESTART

    def _pair(self, context: Context, records: np.ndarray, k: int, pair: np.ndarray, extra: int) -> bool:
        """Write ``[X, Y, 1]`` of step ``k − lag − extra`` into ``pair``; False (untouched) for a clipped window."""
        n, combined, depth = self._n, self._combined, self._depth
        np.dot(self._tables[extra, k % depth], records[2:].reshape(depth, self._record_size), out=combined)
        if self._skip and combined[1, self._sat_col] > 0.5:  # row 1: the window's sum
            return False
        values = self._sample.Eval(context).reshape(3, n)  # q, q̇, q̈ of step k − lag
        qddot = values[2]
        offset = 2 + ((k - self._lag - extra) % depth) * self._record_size  # the record of the sample's own step
        own = records[offset: offset + self._record_size]
        if self._from_applied and not self._measured:  # the default: (q̂, q̂̇, u) of the step, one copy
            pair[:3 * n] = own[self._query_cols]
        else:
            if self._from_applied:
                pair[:2 * n] = own[self._state_cols]
            else:
                pair[:n], pair[n:2 * n] = values[0], values[1]
            pair[2 * n:3 * n] = qddot if self._measured else own[self._u_cols]
        self._plant.SetPositions(self._plant_context, pair[:n])
        average = combined[0]  # row 0: the window average
        self._mass = self._plant.CalcMassMatrix(self._plant_context)
        torque_residual(self._mass, average[self._u_cols], qddot,
                        average[self._eps_cols], out=pair[3 * n:4 * n])
        pair[4 * n] = 1.0
        return True
