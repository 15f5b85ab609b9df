"""What the user states about the robot's position sensors, and the defaults that follow from it.

See :class:`SensingConfig` for the rule that turns the stated sensor into estimator and GP-noise settings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_coeffs

from fl_drake import _validation as v
from fl_drake.config._periods import whole_periods
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.learning import GPConfig

__all__ = ["FRICTION_NOISE_VARIANCE_FLOOR", "NOISE_VARIANCE_FLOOR", "RELATIVE_ACCELERATION_NOISE",
           "RELATIVE_VELOCITY_NOISE", "SensingConfig", "acceleration_average_weights", "causal_slope_weights",
           "fir_weights"]

_WINDOWS = (None, *range(5, 102, 2))  # central differences, then the centred Savitzky–Golay windows
# The rule's constants (measured; see the SensingConfig docstring).
RELATIVE_ACCELERATION_NOISE = 0.04
"""q̈ noise the estimator may leave, as a fraction of the task's acceleration scale (the rule's window)."""
RELATIVE_VELOCITY_NOISE = 0.008
"""q̇ noise the controllers' velocity estimate may leave, as a fraction of the task's velocity scale."""
_VELOCITY_WINDOWS = tuple(range(5, 22, 2))  # the causal quadratic slopes the rule tries (longer ones lag too much)
NOISE_VARIANCE_FLOOR = 1e-5
"""GP noise variance of an ideal sensor [scaled output units²] (the rule's floor)."""
FRICTION_NOISE_VARIANCE_FLOOR = 1e-3
"""The floor when the true plant has stated unmodeled friction [scaled output units²]."""


@dataclass(frozen=True)
class SensingConfig:
    """The position sensor of every joint: resolution, additive noise, delay -- what the user states.

    The learning loop measures joint positions only; this config says how well. Unless the user sets them
    explicitly, the estimator's smoothing window and the residual GP's noise variance follow from it
    (:meth:`recommended_estimator`, :meth:`recommended_gp`); the experiment configs apply the rule when their
    ``estimator`` / ``learning.gp`` are None.

    **The rule.** Per-sample position error variance ``σ_m² = Δ²/12 + σ²`` (uniform quantisation of step
    ``Δ = 2π / 2**encoder_bits`` plus Gaussian noise σ). A finite-difference acceleration with FIR weights c has the
    noise ``σ_q̈ = ‖c‖₂ σ_m`` (central differences: ``√6 σ_m / Tc²``, 4.2 rad/s² at 20 bit and 68 rad/s² at 16 bit,
    1 ms). The estimator is the first of central differences, then centred Savitzky–Golay windows of polyorder 2
    and length 5, 7, …, 101, whose ``σ_q̈`` is at most :data:`RELATIVE_ACCELERATION_NOISE` = 4 % of the task's
    acceleration scale ``a_s`` (the iiwa task: the largest acceleration range of the trajectory, π² = 9.87 rad/s²);
    an ideal sensor gets central differences. The GP noise variance is ``max(floor, (σ_q̈ / 2 a_s)²)`` (scaled
    output units²), the floor 1e-5 (:data:`NOISE_VARIANCE_FLOOR`), or 1e-3 when the user states unmodeled friction in
    the true plant (:data:`FRICTION_NOISE_VARIANCE_FLOOR`: its Coulomb term turns sharply at every velocity reversal,
    and a GP fitted with less noise over-fits it). On the iiwa task at 1 ms: 24 bit → central differences,
    22 bit → window 5, 20 bit → 7, 18 bit → 13, 16 bit → 21, 14 bit → 37, 12 bit → 63; noise variance 1e-5 (ideal)
    and 1.4e-4 – 3.7e-4 otherwise.

    **The controllers' velocity.** Every FL controller differentiates the measured positions causally. The backward
    difference ``(q_k − q_{k−1}) / Tc`` has the noise ``√2 σ_m / Tc`` (0.039 rad/s at 16 bit, 1 ms; times K_D = 20,
    0.8 rad/s² of command noise): measured, it was the floor of even the oracle with a 16-bit encoder
    (nominal/oracle 20 on seed 2). When the stated sensor is not ideal the controllers use instead the slope at the
    newest sample of the least-squares quadratic through the last w samples (:func:`causal_slope_weights`: exact on
    quadratics, noise ``‖c‖₂ σ_m``, a lag-free estimate whose bias grows with w through the cubic term), w the
    smallest of 5, 7, …, 21 whose noise is at most :data:`RELATIVE_VELOCITY_NOISE` = 0.8 % of the task's velocity
    scale ``v_s`` (the iiwa task: the largest velocity range, π rad/s), and the backward difference where it already
    is (:meth:`controller_velocity_weights`); with stated unmodeled friction the backward difference too. On the
    iiwa task at 1 ms: 18 bit and finer → the backward difference, 16 bit → 7 samples, 14 bit → 15, 12 bit → 21 (the
    cap). The estimator of the a-posteriori samples above is unchanged. How w was chosen (16-bit encoder, the 8
    points below; min over joints and points of nominal/learned, and the median over points of its median over
    joints): the backward difference 14.8 / 166,
    quadratic slope over 7 samples 18.4 / 253, 9: 16.4 / 236, 11: 18.7 / 225, 15: 9.6 / 97, 21: 3.6 / 52 (longer
    windows: the bias; nominal/oracle min rises from 20 to 190–210 with 7–15 samples; the learned controller's RMS
    error over joints 1–6 falls 1.3–1.9× on every point, the oracle's 10×). With friction it did not pay: 16 bit +
    friction, 7 samples: min 35.6 instead of 35.3 and higher medians, but the learned RMS error 13 % and 18 % larger
    on two points (seeds 0 and 4 at 0.2, within 3 % elsewhere); 20 bit + friction, 9 samples: min 53.4 instead of
    52.4 (the unfiltered noise, 0.0025 rad/s, is below the target anyway).

    The smoothed q̈ is paired with the same window average of the u and ε that acted
    (:mod:`fl_drake.residual.residual_targets`). Pairing it with the centre step's u and ε instead fails with small
    noise variances (20 bit + friction, window 21, noise 1e-4: nominal/learned ≈ 1 on seed 0).

    **How the constants were chosen** (``python benchmarks/bench_sensing.py --scenarios <s> --candidates W/NV ...``;
    default task, 20 s, min over joints 1–6 of nominal/learned over the 8 points mismatch 0.2 × seeds 0–4 and 0.3 ×
    seeds 0–2; the commanded-u GP input): 20-bit encoder + friction -- window 5/1e-4: 42, 7/1e-4: 66, 9/1e-4: 65,
    9/3e-4: 62, 11/1e-4: 62, 11/1e-3: 46, 15/1e-4: 54; 16-bit encoder -- 15/1e-4: 4.7, 21/1e-4: 8.2, 21/3e-4: 11.3,
    21/1e-3: 11.1, 21/1e-2: 9.2, 27/1e-3: 9.8, 31/1e-3: 12.5 (the least joint everywhere: seed 2, joint 1, whose
    nominal error is 10× smaller than the others'; the median over joints and points is 100–200 for every
    candidate of 21–31 samples). Shorter windows lose to the noise, longer ones to the smoothing; the 20-bit runs
    prefer the small noise variance, the 16-bit ones ≥ 3e-4. Friction with an ideal encoder (``--scenarios
    ideal_friction``): central differences with 1e-5: 0.6, 1e-4: 15, 3.7e-4: 45, 1e-3: 59; window 7 with 3.7e-4: 62;
    and the 20-bit encoder with friction, window 7 with 1e-3: 52 (3.7e-4: 56).

    **The rule, measured** (``python benchmarks/bench_sensing.py --scenarios 20bit_friction 16bit ideal ideal_friction
    16bit_friction``; the default task, 20 s, no setting besides the sensor; final-period RMS ratios over joints 1–6;
    the oracle has the same encoder and velocity estimate and does not know the friction). Measured when the rule was
    chosen, with the controller of that time (ε applied one period after its query); the current controller's figures
    for the first three sensors are in ``docs/results/bench_sensing.json`` and the README:

    ==================================  ===================  =====  =====  =====  =====  =====  =====  =====  =====
    stated sensor (rule: window, GP     point: mismatch 0.2                                     0.3
    noise, controllers' velocity)       seed →                 0      1      2      3      4      0      1      2
    ==================================  ===================  =====  =====  =====  =====  =====  =====  =====  =====
    ``encoder_bits=20, friction=True``  nominal/learned min     63     57     60     67     66     65     52     53
    (7, 1e-3, backward difference)      median                 139    147    112    171    133    169    183    117
    ``encoder_bits=16``                 nominal/learned min    156     73     18    234     31    147     60     22
    (21, 3.5e-4, 7-sample slope)        median                 279    169    179    307    267    344    238    213
                                        nominal/oracle min    1063    559    193   1633    409   1475    807    285
                                        learned/oracle max    28.7   23.5   19.5   16.9   19.5   37.7   37.6   23.7
    the same, backward difference       nominal/learned min     80     52     15    102     31     82     59     16
    (before the velocity rule)          median                 171    145    100    222    190    229    162    147
                                        nominal/oracle min     110     72     20    118     43    152    104     30
                                        learned/oracle max    1.70   1.80   2.14   1.72   2.02   2.14   2.18   2.08
    ideal (central differences, 1e-5,   nominal/learned min    110     61     19    114     43    151     74     26
    backward difference)                median                 278    181    123    332    238    368    276    172
                                        nominal/oracle min     112     67     21    116     44    155     97     31
                                        learned/oracle max    1.07   1.10   1.16   1.08   1.07   1.14   1.30   1.27
    ``friction=True`` (ideal encoder;   nominal/learned min     71     71     65     85     86     72     66     59
    central differences, 1e-3)          median                 148    175    122    185    151    174    232    130
    ``encoder_bits=16, friction=True``  nominal/learned min     49     40     35     46     51     45     37     41
    (21, 1e-3, backward difference)     median                  98     86     59    109     70     95    103     65
    ==================================  ===================  =====  =====  =====  =====  =====  =====  =====  =====

    Where nominal/learned is low with an ideal encoder (seed 2, seed 4: joint 1; seed 1: joint 6) it is low for the
    oracle too: those joints' nominal error is small, and nominal/oracle is the ceiling. With the 16-bit encoder the
    causal quadratic slope lifts that ceiling tenfold (the oracle's RMS error over joints 1–6: 1.9e-4 → 1.8e-5 rad);
    the learned controller's error falls 1.3–1.9× on every point and is now limited by its GP (learned/oracle
    17–38), not by the controllers' velocity: seed 2, joint 1 stays at 18 and 22. With friction the oracle does not
    know it: the learned controller beats it 20–60× (learned/oracle 0.016–0.050). The 16-bit figures are sensitive
    to round-off level changes of the implementation (backward difference, seed 0, joint 1: 60 with the previous
    release's code, 80 now, 90 with the previous GP update order), so read them to ±30 %; the ideal-sensor figures
    are identical to the previous release's.

    Parameters
    ----------
    encoder_bits : int or None
        Resolution: ``2**encoder_bits`` counts per revolution on the joint side, 4 <= bits <= 32; None = ideal
        (unquantised) positions.
    noise_std : float
        Additive Gaussian noise of each position sample [rad], >= 0.
    delay_s : float
        Measurement delay [s], >= 0, a whole number of control periods (checked by :meth:`delay_steps`).
    """

    encoder_bits: int | None = None
    noise_std: float = 0.0
    delay_s: float = 0.0

    def __post_init__(self) -> None:
        o = "SensingConfig"
        object.__setattr__(self, "encoder_bits", v.optional_integer(o, "encoder_bits", self.encoder_bits, 4, 32))
        object.__setattr__(self, "noise_std", v.positive(o, "noise_std", self.noise_std, allow_zero=True,
                                                         unit="rad"))
        object.__setattr__(self, "delay_s", v.positive(o, "delay_s", self.delay_s, allow_zero=True, unit="s"))

    # ------------------------------------------------------------------ what the sensor is
    @property
    def counts_per_revolution(self) -> int | None:
        """``2**encoder_bits``, or None for an ideal sensor."""
        return None if self.encoder_bits is None else 2 ** self.encoder_bits

    @property
    def quantization_step(self) -> float:
        """``Δ = 2π / 2**encoder_bits`` [rad] (0.0 when ideal)."""
        return 0.0 if self.encoder_bits is None else 2.0 * math.pi / 2**self.encoder_bits

    @property
    def measurement_std(self) -> float:
        """``σ_m = sqrt(Δ²/12 + σ²)`` [rad]: the standard deviation of one position sample's error."""
        return math.sqrt(self.quantization_step**2 / 12.0 + self.noise_std**2)

    @property
    def is_ideal(self) -> bool:
        """No quantisation and no noise (the delay does not count)."""
        return self.measurement_std == 0.0

    def delay_steps(self, period_s: float) -> int:
        """The delay in whole control periods.

        Parameters
        ----------
        period_s : float
            Control period Tc [s], > 0.

        Raises
        ------
        ValueError
            If ``delay_s`` is not a whole number of periods (within 1e-9 of one).
        """
        return whole_periods("SensingConfig", self.delay_s, period_s, 1e-9)

    # ------------------------------------------------------------------ the rule
    def controller_velocity_weights(self, period_s: float, velocity_scale: float,
                                    friction: bool = False) -> np.ndarray | None:
        """Causal FIR weights [1/s] of the controllers' velocity estimate (newest first), or None: the backward
        difference ``(q_k − q_{k−1}) / Tc`` (the rule: class docstring).

        Parameters
        ----------
        period_s : float
            Control period Tc [s].
        velocity_scale : float
            The task's velocity scale v_s [rad/s] (the iiwa: the largest velocity range of the desired trajectory).
        friction : bool
            The true plant has stated unmodeled friction (then the backward difference: measured, no gain).
        """
        target = RELATIVE_VELOCITY_NOISE * v.positive("SensingConfig", "velocity_scale", velocity_scale,
                                                      unit="rad/s")
        h = v.positive("SensingConfig", "period_s", period_s, unit="s")
        sigma = self.measurement_std
        if v.boolean("SensingConfig", "friction", friction) or sigma == 0.0 or math.sqrt(2.0) * sigma / h <= target:
            return None
        for window in _VELOCITY_WINDOWS:
            weights = causal_slope_weights(window, 2, h)
            if float(np.linalg.norm(weights)) * sigma <= target:
                return weights
        return causal_slope_weights(_VELOCITY_WINDOWS[-1], 2, h)

    def acceleration_noise_std(self, estimator: EstimatorConfig, period_s: float) -> float:
        """``σ_q̈`` [rad/s²] of the a-posteriori acceleration that ``estimator`` forms from this sensor.

        Parameters
        ----------
        estimator : EstimatorConfig
            Central differences or a Savitzky–Golay window.
        period_s : float
            Sampling period Tc [s].
        """
        return self.measurement_std * _acceleration_gain(estimator, period_s)

    def recommended_estimator(self, period_s: float, acceleration_scale: float) -> EstimatorConfig:
        """The estimator of the rule (class docstring).

        Parameters
        ----------
        period_s : float
            Control period Tc [s].
        acceleration_scale : float
            The task's acceleration scale a_s [rad/s²] (the iiwa: the largest acceleration range of the desired
            trajectory; the Pendubot: the input scale of the acceleration block of its ε_a GP).
        """
        target = RELATIVE_ACCELERATION_NOISE * v.positive("SensingConfig", "acceleration_scale",
                                                          acceleration_scale, unit="rad/s²")
        for window in _WINDOWS:
            candidate = EstimatorConfig(smoothing_window=window, polyorder=2)
            if self.acceleration_noise_std(candidate, period_s) <= target:
                return candidate
        return EstimatorConfig(smoothing_window=_WINDOWS[-1], polyorder=2)

    def recommended_noise_variance(self, estimator: EstimatorConfig, period_s: float, acceleration_scale: float,
                                   friction: bool = False) -> float:
        """The GP noise variance of the rule [scaled output units²] for the given estimator.

        Parameters
        ----------
        estimator : EstimatorConfig
            The estimator in use (recommended or the user's).
        period_s : float
            Control period Tc [s].
        acceleration_scale : float
            The task's acceleration scale a_s [rad/s²].
        friction : bool
            The true plant has stated unmodeled friction (floor :data:`FRICTION_NOISE_VARIANCE_FLOOR`).
        """
        scale = v.positive("SensingConfig", "acceleration_scale", acceleration_scale, unit="rad/s²")
        relative = self.acceleration_noise_std(estimator, period_s) / scale
        floor = FRICTION_NOISE_VARIANCE_FLOOR if v.boolean("SensingConfig", "friction", friction) else \
            NOISE_VARIANCE_FLOOR
        return float(max(floor, (0.5 * relative) ** 2))

    def recommended_gp(self, estimator: EstimatorConfig, period_s: float, acceleration_scale: float,
                       base: GPConfig | None = None, friction: bool = False) -> GPConfig:
        """``base`` (default ``GPConfig()``) with the noise variance of the rule.

        Parameters
        ----------
        estimator : EstimatorConfig
            The estimator in use.
        period_s : float
            Control period Tc [s].
        acceleration_scale : float
            The task's acceleration scale a_s [rad/s²].
        base : GPConfig, optional
            The other GP settings (capacity 200, FIFO by default).
        friction : bool
            The true plant has stated unmodeled friction.
        """
        from dataclasses import replace

        base = GPConfig() if base is None else base
        return replace(base, noise_variance=self.recommended_noise_variance(estimator, period_s, acceleration_scale,
                                                                            friction))


def _acceleration_gain(estimator: EstimatorConfig, period_s: float) -> float:
    """‖c‖₂ of the acceleration weights of ``estimator`` at ``period_s`` [1/s²]."""
    return float(np.linalg.norm(fir_weights(estimator, period_s)[2]))


def causal_slope_weights(window: int, degree: int, period_s: float) -> np.ndarray:
    """FIR weights ``c`` (window,) [1/s], newest first: the slope at the newest sample of the least-squares polynomial
    of ``degree`` through the last ``window`` samples (a causal velocity estimate ``q̇_k ≈ Σ_i c_i q_{k−i}``).

    Exact on polynomials of degree <= ``degree`` (``Σ c_i = 0``, ``−Σ i c_i Tc = 1``, ...); white position noise of
    standard deviation σ_m gives ``‖c‖₂ σ_m``. ``window=2, degree=1`` is the backward difference.

    Parameters
    ----------
    window : int
        Samples, >= degree + 1.
    degree : int
        Polynomial degree, >= 1.
    period_s : float
        Sampling period Tc [s], > 0.
    """
    degree = v.integer("causal_slope_weights", "degree", degree, 1)
    window = v.integer("causal_slope_weights", "window", window, degree + 1)
    h = v.positive("causal_slope_weights", "period_s", period_s, unit="s")
    times = -h * np.arange(window)
    return np.linalg.pinv(np.vander(times, degree + 1, increasing=True))[1]


def fir_weights(estimator: EstimatorConfig, period_s: float) -> np.ndarray:
    """FIR weights ``W`` (3, H) with ``W @ window = (q, q̇, q̈)`` of the window's centre; window newest first.

    Central differences (H = 3): ``q = q_{k−1}``, ``q̇ = (q_k − q_{k−2}) / 2Tc``, ``q̈ = (q_k − 2q_{k−1} + q_{k−2}) /
    Tc²``. A Savitzky–Golay window (H = w): the value and derivatives at the centre of the least-squares polynomial
    of degree ``polyorder`` (:func:`scipy.signal.savgol_coeffs`). ``sample_velocity="backward"`` replaces the
    velocity row by ``q̇ − (Tc/2) q̈``.

    Parameters
    ----------
    estimator : EstimatorConfig
        Central differences or a Savitzky–Golay window.
    period_s : float
        Sampling period Tc [s], > 0.
    """
    v.instance("fir_weights", "estimator", estimator, EstimatorConfig)
    h = v.positive("fir_weights", "period_s", period_s, unit="s")
    if estimator.smoothing_window is None:
        weights = np.array([[0.0, 1.0, 0.0], [0.5 / h, 0.0, -0.5 / h], [1.0 / h**2, -2.0 / h**2, 1.0 / h**2]])
    else:
        w, p = estimator.smoothing_window, estimator.polyorder
        # use="dot" orders the weights oldest first; reverse them to newest first.
        weights = np.vstack([savgol_coeffs(w, p, deriv=d, delta=h, use="dot")[::-1] for d in range(3)])
    if estimator.sample_velocity == "backward":
        weights[1] = weights[1] - 0.5 * h * weights[2]
    return weights


def acceleration_average_weights(estimator: EstimatorConfig, period_s: float) -> np.ndarray:
    """Weights ``w`` (H − 2,) with ``q̈_FIR = Σ_i w_i a_i``: the estimator's q̈ as an average of step accelerations.

    ``a_i = (q_{k−i+1} − 2 q_{k−i} + q_{k−i−1}) / Tc²`` (i = 1 … H − 2) is the second difference centred at window
    index i (step ``k − i``); for a discrete plant at Tc it is exactly the acceleration that the torque of step
    ``k − i`` produced. Every acceleration FIR ``c`` that is exact on polynomials of degree <= 1 (Σc = 0, Σ i c_i = 0)
    is such a combination; ``w`` sums to 1 (exact on t²/2). Central differences: ``w = (1,)``; a Savitzky–Golay
    window of polyorder 2: a positive bump centred on the window (e.g. w = 5: (2/7, 3/7, 2/7)).

    Parameters
    ----------
    estimator : EstimatorConfig
        Central differences or a Savitzky–Golay window.
    period_s : float
        Sampling period Tc [s], > 0.
    """
    c = fir_weights(estimator, period_s)[2]
    h = float(period_s)
    size = c.size
    second_difference = np.zeros((size, size - 2))  # column i − 1: the stencil of a_i on the window
    for i in range(1, size - 1):
        second_difference[i - 1: i + 2, i - 1] = (1.0 / h**2, -2.0 / h**2, 1.0 / h**2)
    weights = np.linalg.lstsq(second_difference, c, rcond=None)[0]
    return weights
