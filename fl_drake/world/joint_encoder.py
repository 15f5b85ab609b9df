"""Joint encoder: the only measurement of the learning loop -- joint positions of the true plant, sampled at Tc.

:class:`JointEncoder` reads the plant state ``(q, v)`` and outputs the measured joint positions, optionally
quantised (an absolute encoder with ``counts_per_revolution`` counts), corrupted by additive Gaussian noise and
delayed by a whole number of samples.

Timing
------
The output is a direct-feedthrough function of the input plus the encoder's own memory, held in discrete state and
shifted by a periodic *unrestricted*-update event at ``period_s``. Let ``k = floor(t / Tc)`` be the current step.

* Before the updates at ``t_k`` the output is computed fresh from the input: ``m_k = measure(q(t_k), k)``. A
  direct-feedthrough estimator and controller feeding a discrete plant at the same period therefore give the plant's
  update at ``t_k`` a torque computed from ``q_k``: no extra period of delay.
* The encoder's update at ``t_k`` stores ``m_k`` together with its step index ``k``. Whenever the stored index equals
  the current step (after the update at ``t_k``, and at any time in ``(t_k, t_{k+1})``) the output is the *held*
  sample. A logger, a publish event or another system's discrete update at ``t_k`` therefore reads the same ``m_k``
  whether it runs before or after the plant's update, and a plant that steps faster than ``Tc``
  (``time_step = Tc / N``, or a continuous plant) sees a true sample-and-hold measurement between the sampling
  instants, not its continuously changing state.

Why an unrestricted update: a discrete MultibodyPlant with sampled output ports (Drake's default,
``MultibodyPlantConfig.use_sampled_output_ports=True``) steps its state in an unrestricted update, and Drake's
Simulator applies all unrestricted updates at ``t_k`` (simultaneously, from the same context) *before* the discrete
updates. A discrete-update encoder would read the plant's *new* state ``q_{k+1}`` at ``t_k`` and store it as the
sample of step k. As an unrestricted update it samples ``q_k`` together with the plant's own step (measured in
``tests/test_finite_difference.py`` for both settings of the plant's sampled output ports).

Without the hold the direct feedthrough would only be a correct sampler if the plant's state changed at multiples
of ``Tc`` alone (a discrete plant with ``time_step = Tc``); with it, any plant time step that divides ``Tc`` works.
If the stored index is not ``k`` (before the update at ``t_k``; or time moved without updates, e.g. ``Eval`` in a
fresh context at some time ``t``) the output is formed fresh: ``m_k`` followed by whatever history is stored.

Quantisation and noise are deterministic functions of ``(seed, k)`` (a counter-based Philox generator keyed by the
seed, with ``k`` in the *second* 64-bit word of its counter), so the output is reproducible and identical whenever it
is evaluated within a step. Why the second word: Philox advances its counter by one per four 64-bit outputs, so
counters ``k`` and ``k + 1`` in the first word would give overlapping streams once more than four normals are drawn
per step (with seven joints, joint 1's noise of step k + 1 was joint 5's of step k); ``k << 64`` leaves 2**64 blocks
to each step (:mod:`fl_drake.world.noise_source` does the same).

Realistic preset and what finite-difference noise means for learning
--------------------------------------------------------------------
``SensingConfig(encoder_bits=20)`` is a 20-bit absolute encoder on the link side (``2**20`` counts/rev, step
``Δ = 2π / 2**20 ≈ 6.0 µrad``), no additive noise and no delay. Justification: single-turn absolute encoders of
industrial robot joints and the output-side encoders of torque-controlled arms are 17-23 bit (serial EnDat/BiSS
read-outs, sampled synchronously with the control cycle well within 1 ms, hence no whole-sample delay); their analog
noise is below one count, so quantisation is the dominant error and is modelled explicitly. The iiwa itself measures
the motor side through a 160:1 gear, which is finer still; 20 bit on the link side is a conservative stand-in.

The learning method differentiates these positions twice. For a uniform quantisation step ``Δ`` with errors
independent between samples (the trajectory moves by more than a few counts per step), each error has variance
``Δ²/12`` and the central second difference ``(q_k - 2 q_{k-1} + q_{k-2}) / Tc²`` has the noise standard deviation
``σ_q̈ = Δ / (Tc² √2)``: about 4 rad/s² for 20 bit at 1 ms and about 68 rad/s² for 16 bit (verified against the
exact finite-sample bounds of the sample variance in ``tests/test_joint_encoder.py``). This is the same order as
the accelerations of a tracking task, and it enters the GP both as input (q̈) and, multiplied by M̂, in the target
-- errors in variables, which biases the learned residual towards a slope ≈ -M̂ in q̈. Halving ``Tc`` quadruples
the noise; smoothing (a centred Savitzky-Golay window in :mod:`fl_drake.residual.finite_difference`) and the
commanded acceleration as GP input are the remedies: a
21-sample window of polyorder 2 has ``σ_q̈ = ||w_q̈||₂ Δ/√12 ≈ 0.023 rad/s²`` at 20 bit and 1 ms (measured in the
tests), about 180× less, at the price of a lag of 10 samples and of averaging the acceleration over ±10 ms.
Additive Gaussian noise of standard deviation ``σ`` gives ``σ_q̈ = √6 σ / Tc²``. The window and the GP noise that
follow from a stated sensor: :class:`fl_drake.config.SensingConfig`.

The history is a one-field step-indexed record (:func:`fl_drake.residual.finite_difference.
shift_history`, the layout of :class:`~fl_drake.residual.step_records.StepRecords`).
"""

from __future__ import annotations

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, LeafSystem, State, ValueProducer

from fl_drake import _validation as v
from fl_drake._sampling import shift_history, step_index
from fl_drake.config.sensing import SensingConfig

__all__ = ["JointEncoder"]


class JointEncoder(LeafSystem):
    """Sampled joint-position measurement of a plant: quantised, noisy and delayed as configured.

    Ports
    -----
    input ``plant_state`` : (nq + nv,)
        The plant's state ``(q, v)``; only ``q`` is used.
    output ``measured_position`` : (nq,)
        The measured joint positions [rad] of step ``k - delay_steps`` (see the module docstring for the timing).

    Discrete state: ``[k_held, n_held, m_k, m_{k-1}, ..., m_{k-d}]`` (step index of the newest
    stored sample, number of valid samples, then ``d + 1`` stored measurements, newest first), shifted at every
    ``period_s``. The shifted state and the output are formed once per tick in a Drake cache entry (prerequisites:
    time, discrete state, ``plant_state``) read by both the output and the shift; an ideal encoder (no quantisation,
    no noise) copies ``q`` without calling :meth:`measure`.

    Parameters
    ----------
    num_positions : int
        nq, >= 1.
    config : SensingConfig or None
        Resolution, noise and delay; None = ideal.
    num_velocities : int or None
        nv, >= 0; None = ``num_positions``.
    period_s : float, optional
        Sampling period Tc [s], > 0 (keyword; default 1e-3 s); ``config.delay_s`` must be whole periods.
    seed : int
        Seed of the noise, >= 0 (keyword). The noise of step k is a deterministic function of (seed, k).
    """

    def __init__(self, num_positions: int, config: SensingConfig | None = None,
                 num_velocities: int | None = None, *, period_s: float | None = None, seed: int = 0):
        super().__init__()
        o = "JointEncoder"
        self._nq = v.integer(o, "num_positions", num_positions, 1)
        self._nv = self._nq if num_velocities is None else v.integer(o, "num_velocities", num_velocities, 0)
        config = SensingConfig() if config is None else v.instance(o, "config", config, SensingConfig)
        period_s = v.positive(o, "period_s", 1e-3 if period_s is None else period_s, unit="s")
        self._delta, self._noise = config.quantization_step, config.noise_std
        self._delay = config.delay_steps(period_s)
        self._config = config
        self._period = float(period_s)
        self._seed = v.integer(o, "seed", seed, 0)
        self._ideal = self._delta == 0.0 and self._noise == 0.0
        self._bits = None  # scratch generator of the noise (state reset before every draw, see _normals)
        self._plant_state_port = self.DeclareVectorInputPort("plant_state", self._nq + self._nv)
        depth = self._delay + 1
        initial = np.concatenate([[-1.0, 0.0], np.zeros(depth * self._nq)])
        self._state_index = self.DeclareDiscreteState(initial)
        self._state_size = initial.size
        self._depth = depth
        # The state after this tick's shift, then the output, formed once per tick (read by the output and the shift).
        self._tick_cache = self.DeclareCacheEntry(
            "stored samples and measurement of the current step",
            ValueProducer(allocate=AbstractValue.Make(np.zeros(self._state_size + self._nq)).Clone,
                          calc=self._calc_tick),
            {self.time_ticket(), self.xd_ticket(), self._plant_state_port.ticket()},
        )
        self._measured_position_port = self.DeclareVectorOutputPort(
            "measured_position",
            self._nq,
            self._calc_measured_position,
            prerequisites_of_calc={self._tick_cache.ticket()},
        )
        self.DeclarePeriodicUnrestrictedUpdateEvent(self._period, 0.0, self._shift)

    @property
    def config(self) -> SensingConfig:
        """The sensing configuration."""
        return self._config

    @property
    def period_s(self) -> float:
        """Sampling period Tc [s]."""
        return self._period

    @property
    def delay_steps(self) -> int:
        """Whole periods of measurement delay."""
        return self._delay

    @property
    def num_positions(self) -> int:
        """nq."""
        return self._nq

    def get_plant_state_input_port(self):
        """Input port ``plant_state`` (nq + nv)."""
        return self._plant_state_port

    def get_measured_position_output_port(self):
        """Output port ``measured_position`` (nq) [rad]."""
        return self._measured_position_port

    def measure(self, q: np.ndarray, step: int) -> np.ndarray:
        """The measurement of positions ``q`` at step ``step``: quantised, then noise added.

        Parameters
        ----------
        q : (nq,) array
            True joint positions [rad].
        step : int
            Step index k (the noise of step k is a function of (seed, k)).

        Returns
        -------
        (nq,) array
            ``Δ·round(q/Δ) + σ·w_k`` [rad] with ``w_k ~ N(0, I)`` drawn from Philox(key=seed, counter=k << 64).
        """
        m = np.array(q, dtype=float)
        if self._delta > 0.0:
            m = self._delta * np.round(m / self._delta)
        if self._noise > 0.0:
            m += self._noise * self._normals(max(int(step), 0))
        return m

    def _normals(self, step: int) -> np.ndarray:
        """``(nq,)`` standard normals of step ``step``: Philox(key=seed, counter=step << 64), reset for every draw."""
        if self._bits is None:
            self._bits = np.random.Philox(key=self._seed, counter=0)
            self._rng, self._fresh = np.random.Generator(self._bits), self._bits.state
        fresh = self._fresh
        self._bits.state = {**fresh, "state": {"counter": np.array([0, step, 0, 0], dtype=np.uint64),
                                               "key": fresh["state"]["key"]}}
        return self._rng.standard_normal(self._nq)

    def _calc_tick(self, context: Context, value: AbstractValue) -> None:
        """Fill the per-tick cache: ``[k, count, samples (depth, nq) newest first, output (nq)]``."""
        nq, size = self._nq, self._state_size
        out = value.get_mutable_value()
        k = step_index(context.get_time(), self._period)

        def measured() -> np.ndarray:
            q = self._plant_state_port.Eval(context)[:nq]
            return q if self._ideal else self.measure(q, k)

        count = shift_history(context.get_discrete_state(self._state_index).get_value(), k, measured, out,
                              self._depth)
        row = 2 + min(self._delay, count - 1) * nq
        out[size:] = out[row: row + nq]

    def _calc_measured_position(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tick_cache.Eval(context)[self._state_size:])

    def _shift(self, context: Context, state: State) -> None:
        state.get_mutable_discrete_state(self._state_index).SetFromVector(
            self._tick_cache.Eval(context)[: self._state_size]
        )
