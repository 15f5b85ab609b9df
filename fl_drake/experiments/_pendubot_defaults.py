"""The Pendubot loop's default sub-configs (internal module of :mod:`fl_drake.experiments`).

Public as ``fl_drake.experiments.pendubot_config.DEFAULT_ACCELERATION_SCALE``, ``default_actuated_learning``,
``default_passive_learning`` and ``default_planner``: the default factories of
:class:`~fl_drake.experiments.PendubotSwingUpConfig`'s ``actuated``, ``offline.passive`` and ``planning.planner``.
"""

from __future__ import annotations

from fl_drake.choices import AccelerationInput, InputKind, PlannerCost, StateSource
from fl_drake.config import ResidualLearningConfig
from fl_drake.learning import GPConfig
from fl_drake.planning.config import SwingUpConfig

__all__ = ["DEFAULT_ACCELERATION_SCALE", "default_actuated_learning", "default_passive_learning", "default_planner"]

DEFAULT_ACCELERATION_SCALE = 50.0
"""Input scale of the acceleration block of ε_a [rad/s²] when ``actuated.input_scale`` is None; also the task's
acceleration scale ``a_s`` of the sensor-aware rule."""


def default_actuated_learning() -> ResidualLearningConfig:
    """The online ε_a settings: X = (q̂, q̂̇, u) of the applied estimate and command, scales (1, 1, 10, 10, 50), 0.5 N·m.

    The shared defaults of :class:`~fl_drake.config.ResidualLearningConfig` (commanded acceleration, applied state,
    clipped steps skipped) with the Pendubot's scales; ``gp`` None: capacity 200 and the sensor-aware noise variance
    (:meth:`~fl_drake.config.SensingConfig.recommended_gp`). The paper's measured q̈_a in X put the finite-difference
    noise of a 16-bit encoder into the GP's input: with the exact model, 0/3 first trials (seeds 0–2) swung up with it,
    3/3 with the command (and 3/3 without ε_a at all).

    The delay search covers 40 ms (``max_unannounced_delay_s``; the shared default is 10 ms), the range of DFKI's
    robustness protocol: the swing-up starts hanging at rest, so the deeper search's later start of learning (its
    records must cover every candidate) costs nothing there. Measured on the committed robustness policy, online
    delay row (0–40 ms, 21 values): 1/21 without the search, 6/21 with 10 ms, 17/21 with 40 ms.
    """
    return ResidualLearningConfig(acceleration_input=AccelerationInput.COMMANDED, state_source=StateSource.APPLIED,
                                  skip_saturated=True, input_scale=(1.0, 1.0, 10.0, 10.0, DEFAULT_ACCELERATION_SCALE),
                                  output_scale=0.5, max_unannounced_delay_s=0.04)


def default_passive_learning() -> ResidualLearningConfig:
    """The offline ε_u settings: X_u = (q, q̇, q̈_a) of the smoothed trial, scales (1, 1, 5, 5, 20), bounded fit.

    Capacity 300 over all trials (most recent kept), initial noise variance 1e-2, output scale = the data's std,
    lengthscales fitted in [0.3, 2] (a finite upper bound keeps ε_u local: with long lengthscales the fit
    extrapolated tens of rad/s² to the unvisited goal and made the re-planned problem infeasible), signal variance in
    [1e-3, 4], noise variance in [1e-4, 1]. The offline ε_a the planner uses is fitted with the same settings.
    """
    return ResidualLearningConfig(acceleration_input=AccelerationInput.MEASURED, state_source=StateSource.SAMPLE,
                                  skip_saturated=False, gp=GPConfig(capacity=300, noise_variance=1e-2),
                                  input_scale=(1.0, 1.0, 5.0, 5.0, 20.0), fit_hyperparameters=True,
                                  lengthscale_bounds=(0.3, 2.0), signal_variance_bounds=(1e-3, 4.0),
                                  noise_variance_bounds=(1e-4, 1.0))


def default_planner() -> SwingUpConfig:
    """The RealAIGym v2 score as the plan's cost, T in [1, 8] s, 6 cold starts (2 more beside a warm start).

    Decision input q̈_a: the torque bound then includes the learned ε_a, densely along each interval. The cost was
    chosen on executed trials (30 % mismatch, seeds 0–2, ``python benchmarks/bench_pendubot_costs.py --seeds 3``;
    v2 score of the successful trial, median / min; every cost needed 2 trials):

    ===========  ==============  ==============
    cost         default robot   DFKI C.0
    ===========  ==============  ==============
    min_time     0.30 / 0.29     0.59 / 0.59 (2/3 learned)
    effort       0.36 / 0.34     0.62 / 0.62
    energy       0.25 / 0.21     0.30 / 0.27
    leaderboard  0.58 / 0.33     0.67 / 0.49
    ===========  ==============  ==============

    The leaderboard cost's cold starts sometimes end in slow pumping plans (T ≈ 3.5–7 s) that score 0.3–0.5; with
    ``ReplanningConfig.seed_cost`` = effort (the default: plan with the effort cost first, then warm-start the
    leaderboard cost from it) the 10 seeds of the DFKI C.0 robot scored 0.669–0.677, the default robot's median
    0.58 (``python benchmarks/bench_swingup.py [--robot dfki_c0]``). With 2 starts instead of 6 the DFKI minimum
    fell to 0.42.
    """
    return SwingUpConfig(input_kind=InputKind.ACCELERATION, cost=PlannerCost.LEADERBOARD, min_duration=1.0,
                         max_duration=8.0, num_starts=6, cold_starts_with_warm=2)
