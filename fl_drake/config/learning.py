"""How a residual is learned: training-pair choices, the GP's dataset and numerics, kernel and input scaling.

One :class:`ResidualLearningConfig` per residual, shared by both robots: the iiwa's torque residual ε
(``IiwaTrackingConfig.learning``), the Pendubot's online actuated residual ε_a and its passive residual ε_u fitted
between trials (``PendubotSwingUpConfig.actuated`` / ``.offline.passive``). The GP's own numerics are one
:class:`~fl_drake.learning.GPConfig`; left as None it is chosen from what the run states about its sensors
(:meth:`fl_drake.config.SensingConfig.recommended_gp`), so a user who states a 16-bit encoder gets GP noise settings
that fit it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from fl_drake import _validation as v
from fl_drake.choices import AccelerationInput, AccelerationScale, StateSource
from fl_drake.learning import GPConfig

__all__ = ["ResidualLearningConfig"]


def _bounds(owner: str, name: str, value: object) -> tuple[float, float]:
    pair = v.real_tuple(owner, name, value, size=2, low=0.0, low_open=True)
    if pair[0] > pair[1]:
        raise v.fail(owner, name, "a pair (low, high) with 0 < low <= high", value)
    return pair


@dataclass(frozen=True)
class ResidualLearningConfig:
    """One residual GP: what its training pairs are, how its dataset behaves, how its inputs are scaled.

    Parameters
    ----------
    acceleration_input : AccelerationInput
        Acceleration block of the training input X: ``"commanded"`` u of the step (no finite-difference noise in X;
        the default for both robots) or ``"measured"`` q̈ (the paper's X = (q, q̇, q̈)). Queries are (q, q̇, u) either
        way.
    state_source : StateSource
        (q, q̇) of X: ``"applied"`` (the estimate the controller used at that step) or ``"sample"`` (the estimator's
        a-posteriori, possibly smoothed, sample).
    skip_saturated : bool
        Drop the pairs of steps whose actuation was clipped (the identity behind Y needs the unclipped torque).
    gp : GPConfig or None
        Dataset policy and numerics (capacity [samples], noise variance [scaled output units²], selection,
        decimation, refactorisation period, jitter). None = chosen from the sensing
        (:meth:`~fl_drake.config.SensingConfig.recommended_gp`).
    lengthscale_factor : float
        Every lengthscale, in units of its input's scale; > 0.
    signal_variance : float
        GP prior variance [scaled output units²]; > 0.
    acceleration_scale : AccelerationScale
        Input scale of the acceleration block when scales come from the task: one common scale, the task's largest
        acceleration range (default), or each joint's own range.
    input_scale : tuple[float, ...] or None
        Explicit input scales (one per GP input, > 0) [rad, rad/s, rad/s²]; None = from the task (the iiwa
        rule of :func:`fl_drake.residual.residual_gp_for_task`).
    output_scale : float or tuple[float, ...] or None
        Explicit output scale(s) (> 0) [N·m or rad/s²]; None = from the task (``max(mismatch, 0.05)`` times the RMS
        nominal torque per joint, floor 0.1 N·m) or, for an offline fit, from the data's standard deviation.
    fit_hyperparameters : bool
        Maximise the marginal likelihood (L-BFGS-B) whenever the GP is refitted offline (between Pendubot trials);
        online GPs keep their kernel.
    lengthscale_bounds, signal_variance_bounds, noise_variance_bounds : tuple[float, float]
        Bounds (0 < low <= high) of that fit, in scaled units. A finite upper lengthscale bound keeps an offline
        residual local: with long lengthscales the passive fit extrapolated tens of rad/s² to the unvisited goal.
    max_unannounced_delay_s : float
        Largest measurement delay beyond the stated one that the fully actuated pairing searches online [s], >= 0
        (whole periods, rounded down; 0 = trust the stated delay). Each tick the pairing checks which extra lag
        of the torque best explains the measured accelerations and pairs with it
        (:class:`~fl_drake.residual.TorqueResidualTarget`, output ``estimated_delay``). Only with an unsmoothed
        estimator (central differences: the ideal-sensing default); a smoothing window (a stated coarse encoder)
        turns it off. Stating the delay in :class:`~fl_drake.config.SensingConfig` stays the exact path.
    inertia_memory_s : float
        Forgetting time constant [s], >= 0, of the fully actuated pairing's online estimate of the inertia error
        ``ΔM̂`` (0 = off: the plain pairing of before): the slope of ``Y = ΔM q̈ + Δn`` in the acceleration, which
        the GP's 0.2-s window cannot resolve; the GP then learns ``Y − ΔM̂ q̈`` and the prediction adds ``ΔM̂ u``
        (:class:`~fl_drake.residual.inertia_error_estimate.InertiaErrorEstimate`). Measured (iiwa, 20 % mismatch,
        a 2-kg payload 8 cm off the flange axis at 10 s, seed 0): without it the wrist's inertia grows 22× while
        the feedback keeps the nominal one, the learning loop's gain ``M⁻¹ΔM`` reaches 0.96, and the run never
        recovers (final / before 6.0); with it, recovery in 0.38 s, final / before 1.58
        (``benchmarks/bench_payload.py`` for the grid). A 0.2-s memory let the estimate fade and the wrist ring
        again. Only with an unsmoothed estimator (as the delay search): a smoothing window (a stated coarse
        encoder) turns it off.
    inertia_excitation : float
        Ridge level of that estimate [rad/s²], > 0: second differences of the measured q̈ well below it (steady
        tracking: about 1e-4 rad/s² on the iiwa task) leave ``ΔM̂`` at 0. Measured on probe runs: with 0.01 the
        few differences of a start-up (2-s-period task, seed 0) overestimated the wrist's inertia 12× (loop gain
        −15) and the arm diverged; with 0.1, a 4-kg axial (seed 0) and a 2-kg offset payload (seed 1) diverged;
        1.0 diverged in none, at the price of slower 4-kg recoveries; 3.0 was worse on 4 kg axial.
    extrapolation_limit : float
        Trust region of the fully actuated learner's prediction around its newest sample [GP output scales per
        output], >= 0 (0 = none): the GP mean at the query is clipped to within this many times
        ``max(output scale, |latest target|)``, plus the targets' own tick-to-tick noise, of the latest target
        (:class:`~fl_drake.residual.GaussianProcessResidualLearner`). Measured: steady tracking departs by < 0.005
        output scales; in the first 50 ms after a 2-kg payload the GP, fitting the old and the new regime side by
        side with its small noise, departed by up to 32 (22 N·m), alternating in sign from tick to tick.
        ``bench_payload`` (0.5–4 kg, two places, seeds 0–2): 22 of 24 runs within the issue-17 targets (0.5–2 kg
        all 18, recovery ≤ 0.52 s, final / before ≤ 1.45; 4 kg 4 of 6: recoveries 3.1 s and 1.25 s missed). Without
        the noise term the clip passed single targets' noise to the command (through LCM with a 20-bit encoder and
        friction: 2.4–7.7× worse than nominal). Only
        with an unsmoothed estimator: with a stated 16-bit encoder (window 21) this limit and the inertia estimate
        made the final-period error 2–3× larger (1.5e-4–7.9e-4 rad against 9.1e-5–2.9e-4 on joints 1–6, seed 0).
    """

    acceleration_input: AccelerationInput = AccelerationInput.COMMANDED
    state_source: StateSource = StateSource.APPLIED
    skip_saturated: bool = True
    gp: GPConfig | None = None
    lengthscale_factor: float = 1.0
    signal_variance: float = 1.0
    acceleration_scale: AccelerationScale = AccelerationScale.COMMON
    input_scale: tuple[float, ...] | None = None
    output_scale: float | tuple[float, ...] | None = None
    fit_hyperparameters: bool = False
    lengthscale_bounds: tuple[float, float] = (1e-2, 1e3)
    signal_variance_bounds: tuple[float, float] = (1e-4, 1e4)
    noise_variance_bounds: tuple[float, float] = (1e-8, 1e1)
    max_unannounced_delay_s: float = 0.01
    inertia_memory_s: float = 2.0
    inertia_excitation: float = 1.0
    extrapolation_limit: float = 0.05

    def __post_init__(self) -> None:
        o = "ResidualLearningConfig"
        set_ = object.__setattr__
        set_(self, "acceleration_input", v.choice(o, "acceleration_input", self.acceleration_input,
                                                  AccelerationInput))
        set_(self, "state_source", v.choice(o, "state_source", self.state_source, StateSource))
        set_(self, "skip_saturated", v.boolean(o, "skip_saturated", self.skip_saturated))
        v.instance(o, "gp", self.gp, GPConfig, optional=True)
        set_(self, "lengthscale_factor", v.positive(o, "lengthscale_factor", self.lengthscale_factor))
        set_(self, "signal_variance", v.positive(o, "signal_variance", self.signal_variance))
        set_(self, "acceleration_scale", v.choice(o, "acceleration_scale", self.acceleration_scale,
                                                  AccelerationScale))
        if self.input_scale is not None:
            set_(self, "input_scale", v.real_tuple(o, "input_scale", self.input_scale, low=0.0, low_open=True))
        if self.output_scale is not None:
            set_(self, "output_scale", v.per_joint(o, "output_scale", self.output_scale, 0.0, low_open=True))
        set_(self, "fit_hyperparameters", v.boolean(o, "fit_hyperparameters", self.fit_hyperparameters))
        for name in ("lengthscale_bounds", "signal_variance_bounds", "noise_variance_bounds"):
            set_(self, name, _bounds(o, name, getattr(self, name)))
        set_(self, "max_unannounced_delay_s", v.positive(o, "max_unannounced_delay_s", self.max_unannounced_delay_s,
                                                         allow_zero=True, unit="s"))
        set_(self, "inertia_memory_s", v.positive(o, "inertia_memory_s", self.inertia_memory_s, allow_zero=True,
                                                  unit="s"))
        set_(self, "inertia_excitation", v.positive(o, "inertia_excitation", self.inertia_excitation, unit="rad/s²"))
        set_(self, "extrapolation_limit", v.positive(o, "extrapolation_limit", self.extrapolation_limit,
                                                     allow_zero=True, unit="output scales"))
        if not math.isfinite(self.lengthscale_bounds[1]):  # pragma: no cover - real_tuple rejects inf already
            raise v.fail(o, "lengthscale_bounds", "finite bounds", self.lengthscale_bounds)

    def with_gp(self, **changes: object) -> ResidualLearningConfig:
        """A copy whose GP config has ``changes`` (starting from ``GPConfig()`` if ``gp`` is None).

        Parameters
        ----------
        **changes
            :class:`~fl_drake.learning.GPConfig` fields, e.g. ``capacity=500``.
        """
        return replace(self, gp=replace(GPConfig() if self.gp is None else self.gp, **changes))
