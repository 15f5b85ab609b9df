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
seed with counter ``k``), so the output is reproducible and identical whenever it is evaluated within a step.

Realistic preset and what finite-difference noise means for learning
--------------------------------------------------------------------
:meth:`EncoderConfig.realistic` is a 20-bit absolute encoder on the link side (``2**20`` counts/rev, step
``Δ = 2π / 2**20 ≈ 6.0 µrad``), no additive noise and no delay. Justification: single-turn absolute encoders of
industrial robot joints and the output-side encoders of torque-controlled arms are 17-23 bit (serial EnDat/BiSS
read-outs, sampled synchronously with the control cycle well within 1 ms, hence no whole-sample delay); their analog
noise is below one count, so quantisation is the dominant error and is modelled explicitly. The iiwa itself measures
the motor side through a 160:1 gear, which is finer still; 20 bit on the link side is a conservative stand-in.

The learning method differentiates these positions twice. For a uniform quantisation step ``Δ`` with errors
independent between samples (the trajectory moves by more than a few counts per step), each error has variance
``Δ²/12`` and the central second difference ``(q_k - 2 q_{k-1} + q_{k-2}) / Tc²`` has the noise standard deviation
``σ_q̈ = Δ / (Tc² √2)``: about 4 rad/s² for 20 bit at 1 ms and about 68 rad/s² for 16 bit (verified by
``tests/test_joint_encoder.py``). This is the same order as the accelerations of a tracking task, and it enters the
GP both as input (q̈) and, multiplied by M̂, in the target -- errors in variables, which biases the learned residual
towards a slope ≈ -M̂ in q̈. Halving ``Tc`` quadruples the noise; smoothing (a centred Savitzky-Golay window in
:mod:`fl_drake.systems.finite_difference`) or using the commanded acceleration as GP input are the remedies: a
21-sample window of polyorder 2 has ``σ_q̈ = ||w_q̈||₂ Δ/√12 ≈ 0.023 rad/s²`` at 20 bit and 1 ms (measured in the
tests), about 180× less, at the price of a lag of 10 samples and of averaging the acceleration over ±10 ms.
Additive Gaussian noise of standard deviation ``σ`` gives ``σ_q̈ = √6 σ / Tc²``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.systems.framework import BasicVector, Context, LeafSystem, State, ValueProducer

__all__ = ["EncoderConfig", "JointEncoder"]

_STEP_TOLERANCE = 1e-6  # fraction of a period: t within this of a sample instant counts as that instant


def _step_index(time: float, period_s: float) -> int:
    """Index ``k = floor(t / Tc)`` of the sampling step that contains ``time``, robust to rounding at ``t_k``."""
    return math.floor(time / period_s + _STEP_TOLERANCE)


def _is_int(value: object) -> bool:
    return isinstance(value, int | np.integer) and not isinstance(value, bool)


@dataclass(frozen=True)
class EncoderConfig:
    """Configuration of a :class:`JointEncoder`.

    Parameters
    ----------
    period_s : float
        Sampling period Tc [s], > 0.
    counts_per_revolution : int or None
        Counts per revolution of the (absolute) encoder, >= 2; the measurement is rounded to the nearest count,
        step ``Δ = 2π / counts`` [rad]. None = no quantisation.
    noise_std : float
        Standard deviation of the additive Gaussian noise [rad], >= 0 (added after quantisation).
    delay_steps : int
        Whole samples of delay, >= 0: the output during step k is the measurement of step ``k - delay_steps``
        (the oldest available one while fewer samples exist).
    seed : int
        Seed of the noise, >= 0. The noise of step k is a deterministic function of (seed, k).
    """

    period_s: float = 1e-3
    counts_per_revolution: int | None = None
    noise_std: float = 0.0
    delay_steps: int = 0
    seed: int = 0

    def __post_init__(self) -> None:
        if not (isinstance(self.period_s, int | float) and math.isfinite(self.period_s) and self.period_s > 0):
            raise ValueError(f"EncoderConfig.period_s: expected a finite value > 0 [s], received {self.period_s!r}")
        counts = self.counts_per_revolution
        if counts is not None and not (_is_int(counts) and counts >= 2):
            raise ValueError(f"EncoderConfig.counts_per_revolution: expected None or an int >= 2, received {counts!r}")
        if not (isinstance(self.noise_std, int | float) and math.isfinite(self.noise_std) and self.noise_std >= 0):
            raise ValueError(
                f"EncoderConfig.noise_std: expected a finite value >= 0 [rad], received {self.noise_std!r}"
            )
        if not (_is_int(self.delay_steps) and self.delay_steps >= 0):
            raise ValueError(f"EncoderConfig.delay_steps: expected an int >= 0, received {self.delay_steps!r}")
        if not (_is_int(self.seed) and self.seed >= 0):
            raise ValueError(f"EncoderConfig.seed: expected an int >= 0, received {self.seed!r}")

    @property
    def quantization_step(self) -> float:
        """Quantisation step ``Δ = 2π / counts_per_revolution`` [rad] (0.0 without quantisation)."""
        return 0.0 if self.counts_per_revolution is None else 2.0 * math.pi / self.counts_per_revolution

    @classmethod
    def from_bits(cls, bits: int | None, period_s: float = 1e-3) -> EncoderConfig:
        """An encoder of ``2**bits`` counts per revolution (None = ideal), no noise, no delay.

        Parameters
        ----------
        bits : int or None
            Resolution in bits, 1 <= bits <= 62; None for an ideal (unquantised) encoder.
        period_s : float
            Sampling period Tc [s].
        """
        if bits is None:
            return cls(period_s=period_s)
        if not (_is_int(bits) and 1 <= bits <= 62):
            raise ValueError(f"EncoderConfig.from_bits: bits: expected None or an int in [1, 62], received {bits!r}")
        return cls(period_s=period_s, counts_per_revolution=2 ** int(bits))

    @classmethod
    def realistic(cls, period_s: float = 1e-3) -> EncoderConfig:
        """The documented realistic preset: a 20-bit link-side absolute encoder, no noise, no delay.

        See the module docstring for the justification and for the finite-difference noise it implies
        (σ_q̈ ≈ 4 rad/s² at 1 ms).

        Parameters
        ----------
        period_s : float
            Sampling period Tc [s].
        """
        return cls(period_s=period_s, counts_per_revolution=2**20, noise_std=0.0, delay_steps=0)


class JointEncoder(LeafSystem):
    """Sampled joint-position measurement of a plant: quantised, noisy and delayed as configured.

    Ports
    -----
    input ``plant_state`` : (nq + nv,)
        The plant's state ``(q, v)``; only ``q`` is used.
    output ``measured_position`` : (nq,)
        The measured joint positions [rad] of step ``k - delay_steps`` (see the module docstring for the timing).

    Discrete state: ``[k_held, n_held, m_k, m_{k-1}, ..., m_{k-d}]`` (step index of the newest stored sample,
    number of valid samples, then ``d + 1`` stored measurements, newest first), shifted at every ``period_s``.
    The shifted state and the output are formed once per tick in a Drake cache entry (prerequisites: time,
    discrete state, ``plant_state``) read by both the output and the shift; an ideal encoder (no quantisation,
    no noise) copies ``q`` without calling :meth:`measure`.

    Parameters
    ----------
    num_positions : int
        nq, >= 1.
    config : EncoderConfig or None
        Sampling, quantisation, noise and delay; None = ideal encoder at 1 ms.
    num_velocities : int or None
        nv, >= 0; None = ``num_positions``.
    """

    def __init__(self, num_positions: int, config: EncoderConfig | None = None, num_velocities: int | None = None):
        super().__init__()
        if not (_is_int(num_positions) and num_positions >= 1):
            raise ValueError(f"JointEncoder: num_positions: expected an int >= 1, received {num_positions!r}")
        if num_velocities is None:
            num_velocities = num_positions
        if not (_is_int(num_velocities) and num_velocities >= 0):
            raise ValueError(f"JointEncoder: num_velocities: expected None or an int >= 0, received {num_velocities!r}")
        if config is None:
            config = EncoderConfig()
        if not isinstance(config, EncoderConfig):
            raise ValueError(f"JointEncoder: config: expected an EncoderConfig or None, received {config!r}")
        self._nq = int(num_positions)
        self._nv = int(num_velocities)
        self._config = config
        self._delta = config.quantization_step
        depth = config.delay_steps + 1
        initial = np.concatenate([[-1.0, 0.0], np.zeros(depth * self._nq)])
        self._state_index = self.DeclareDiscreteState(initial)
        self._state_size = initial.size
        self._depth = depth
        self._ideal = self._delta == 0.0 and config.noise_std == 0.0
        self._plant_state_port = self.DeclareVectorInputPort("plant_state", self._nq + self._nv)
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
        self.DeclarePeriodicUnrestrictedUpdateEvent(config.period_s, 0.0, self._shift)

    @property
    def config(self) -> EncoderConfig:
        """The encoder's configuration."""
        return self._config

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
            ``Δ·round(q/Δ) + σ·w_k`` [rad] with ``w_k ~ N(0, I)`` drawn from Philox(key=seed, counter=k).
        """
        m = np.array(q, dtype=float)
        if self._delta > 0.0:
            m = self._delta * np.round(m / self._delta)
        if self._config.noise_std > 0.0:
            rng = np.random.Generator(np.random.Philox(key=self._config.seed, counter=max(int(step), 0)))
            m = m + self._config.noise_std * rng.standard_normal(self._nq)
        return m

    def _calc_tick(self, context: Context, value: AbstractValue) -> None:
        """Fill the per-tick cache: ``[k, count, samples (depth, nq) newest first, output (nq)]``."""
        nq, depth, size = self._nq, self._depth, self._state_size
        out = value.get_mutable_value()
        k = _step_index(context.get_time(), self._config.period_s)
        x = context.get_discrete_state(self._state_index).get_value()
        held_count = int(x[1] + 0.5)  # the step index and count are stored as float integers
        samples = out[2:size]
        if held_count > 0 and x[0] == k:
            samples[:] = x[2:]
            count = held_count
        else:  # the current measurement followed by the stored history
            q = self._plant_state_port.Eval(context)[:nq]
            samples[:nq] = q if self._ideal else self.measure(q, k)
            samples[nq:] = x[2: size - nq]
            count = min(held_count + 1, depth)
        out[0], out[1] = float(k), float(count)
        row = min(self._config.delay_steps, count - 1)
        out[size:] = samples[row * nq: (row + 1) * nq]

    def _calc_measured_position(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self._tick_cache.Eval(context)[self._state_size:])

    def _shift(self, context: Context, state: State) -> None:
        state.get_mutable_discrete_state(self._state_index).SetFromVector(
            self._tick_cache.Eval(context)[: self._state_size]
        )
