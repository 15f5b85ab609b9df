"""The RealAIGym global protocol ("v3") as an experiment: :func:`run_global_swingup`, :func:`simulate_global_protocol`.

From rest hanging down, a DFKI-style controller (``init_()``, ``get_control_output_(x, t)``) runs on the true double
pendulum and is switched off at the times of a :class:`~fl_drake.analysis.uptime.GlobalResets` schedule while a
point PID sends both joints to random positions; the score is the fraction of the run with the tip above
``0.9 (l1 + l2)`` (:func:`~fl_drake.analysis.uptime.uptime_score`).

**Resets** mirror ``GlobalPolicyTestingControllerV2`` (``dfki-ric-underactuated-lab/double_pendulum``, see
:mod:`fl_drake.analysis.uptime`): at the steps ``t_k`` in ``[times[i], times[i] + 0.2 s)`` the controller is not
called and both joints get ``clip(clip(Kp e + Ki Σe dt + Kd Δe / dt) + g(q))`` toward ``states[i, :2]`` (Kp, Ki,
Kd = 10, 0.1, 1; ``e = states[i, :2] − q`` *not* wrapped, as DFKI's ``PointPIDController(modulo_angles=False)``:
a robot that has turned over n times is driven back by n turns; D = 0 on a window's first two steps; ``g`` the
true gravity torque; clips at ±``torque_limit``). Unlike that file the PID's sums restart at each reset and the
window is the grid steps inside 0.2 s (DFKI's timer runs one step more). 0.2 s does not reach the target: on C.0
from rest the error drops to about a fifth, and a fast swing can leave it larger than at the start.

**Plant and record.** Fixed-step RK4 at ``dt`` on ``M(q) q̈ + n(q, q̇) = τ`` (:class:`~fl_drake.planning.
residual_dynamics.PendubotDynamics`, viscous damping included), the torque held over each step, as DFKI's
simulator. The record holds every grid point ``0, dt, …, duration`` (one sample more than DFKI's CSV);
``torques[k]`` acts over ``[t_k, t_k+1)`` and the last row, which nothing follows, is 0.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from fl_drake import _validation as v
from fl_drake.analysis.uptime import UPTIME_HEIGHT_FRACTION, GlobalResets, draw_global_resets, uptime_s, uptime_score
from fl_drake.models import PendubotParameters
from fl_drake.planning.residual_dynamics import PendubotDynamics

if TYPE_CHECKING:
    from fl_drake.experiments.pendubot_policy import SwingUpPolicy

__all__ = ["GlobalSwingUpResult", "run_global_swingup", "simulate_global_protocol"]

RESET_GAINS = (10.0, 0.1, 1.0)
"""(Kp [N·m/rad], Ki [N·m/(rad·s)], Kd [N·m·s/rad]) of the reset PID (the benchmark's)."""
SWINGUP_HOLD_S = 0.5
"""A segment is a swing-up when the tip is above the line over its last ``min(SWINGUP_HOLD_S, length)`` [s]."""


class _ResetPid:
    """The benchmark's point PID toward one target, gravity-compensated with the true model (one reset window)."""

    def __init__(self, target: np.ndarray, dt: float, limit: float, model: PendubotDynamics) -> None:
        self.target, self.dt, self.limit, self.model = target, dt, limit, model
        self.error_sum, self.last_error, self.calls = np.zeros(2), np.zeros(2), 0

    def torque(self, x: np.ndarray) -> np.ndarray:
        kp, ki, kd = RESET_GAINS
        e = self.target - x[:2]
        self.error_sum += e
        self.calls += 1
        d = kd * (e - self.last_error) / self.dt if self.calls > 2 else np.zeros(2)
        self.last_error = e
        pid = np.clip(kp * e + ki * self.error_sum * self.dt + d, -self.limit, self.limit)
        gravity = np.array(self.model.bias(x[0], x[1], 0.0, 0.0))
        return np.clip(pid + gravity, -self.limit, self.limit)


def _rk4(model: PendubotDynamics, x: np.ndarray, tau: np.ndarray, dt: float) -> np.ndarray:
    def f(s: np.ndarray) -> np.ndarray:
        m11, m12, m22 = model.mass_matrix_entries(s[1])
        n1, n2 = model.bias(s[0], s[1], s[2], s[3])
        r1, r2 = tau[0] - n1, tau[1] - n2
        det = m11 * m22 - m12 * m12
        return np.array([s[2], s[3], (m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det])

    k1 = f(x)
    k2 = f(x + 0.5 * dt * k1)
    k3 = f(x + 0.5 * dt * k2)
    k4 = f(x + dt * k3)
    return x + dt / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@dataclass(frozen=True)
class GlobalSwingUpResult:
    """One global-protocol run (:func:`simulate_global_protocol`). N samples, M resets, K = M + 1 segments.

    The run is cut into segments: from the start, and from the end of each reset window (where the controller
    takes over), to the next reset's start or the end of the run. A segment *is a swing-up* when it is longer than
    0 s and the tip is strictly above the line at every sample of its last ``min(0.5 s, length)`` (so a segment the
    PID handed back above the line and the controller kept there counts). Uptimes use the benchmark's weighting
    (:func:`~fl_drake.analysis.uptime.uptime_s`: sample ``k`` stands for ``(t_{k−1}, t_k]``), so
    ``segment_uptimes_s.sum() + reset_uptimes_s.sum() == uptime_s``. Arrays are read-only.

    Attributes
    ----------
    times : numpy.ndarray
        ``(N,)`` sample times ``k dt``, 0 to the run's duration inclusive [s].
    states : numpy.ndarray
        ``(N, 4)`` true states ``(q1, q2, q̇1, q̇2)`` at ``times`` [rad, rad, rad/s, rad/s].
    torques : numpy.ndarray
        ``(N, 2)`` torque applied over ``[t_k, t_k+1)`` [N·m]; the last row is 0 (nothing follows it).
    controlled : numpy.ndarray
        ``(N,)`` bool: the controller's torque was applied from sample ``k`` (False in reset windows and at the end).
    reset_times : numpy.ndarray
        ``(M,)`` scheduled reset times [s].
    reset_states : numpy.ndarray
        ``(M, 4)`` reset targets ``(q1, q2, 0, 0)`` [rad, rad, rad/s, rad/s].
    reset_windows_s : numpy.ndarray
        ``(M, 2)`` first PID step's time and the controller's next time (the window on the grid) [s].
    hand_back_states : numpy.ndarray
        ``(M, 4)`` true state at each window's end, where the PID left it [rad, rad, rad/s, rad/s].
    uptime_s : float
        Time with the tip strictly above ``0.9 (l1 + l2)``, reset windows included [s].
    score : float
        ``uptime_s / duration_s`` (the v3 score), in [0, 1].
    duration_s : float
        Duration of the run [s].
    swingups : int
        Number of segments that are swing-ups (above), in [0, K].
    segment_bounds_s : numpy.ndarray
        ``(K, 2)`` start and end time of each segment [s].
    segment_uptimes_s : numpy.ndarray
        ``(K,)`` uptime within each segment [s].
    reset_uptimes_s : numpy.ndarray
        ``(M,)`` uptime within each reset window [s].
    time_to_up_s : numpy.ndarray
        ``(K,)`` time from a segment's start to the first sample from which the tip stays above the line to the
        segment's end [s]; 0 if it never left it, NaN if it is not above at the segment's end.
    call_times_s : numpy.ndarray
        ``(C,)`` wall time of each ``get_control_output_`` call, ``time.perf_counter`` [s].
    """

    times: np.ndarray
    states: np.ndarray
    torques: np.ndarray
    controlled: np.ndarray
    reset_times: np.ndarray
    reset_states: np.ndarray
    reset_windows_s: np.ndarray
    hand_back_states: np.ndarray
    uptime_s: float
    score: float
    duration_s: float
    swingups: int
    segment_bounds_s: np.ndarray
    segment_uptimes_s: np.ndarray
    reset_uptimes_s: np.ndarray
    time_to_up_s: np.ndarray
    call_times_s: np.ndarray

    def summary(self) -> dict[str, Any]:
        """JSON-ready figures: score, uptime, swing-ups, per-segment uptimes and times to up (None for NaN), and
        the controller's call time (p50, p99, max) [ms] (None without calls)."""
        ms = [float(np.percentile(self.call_times_s, p)) * 1e3 for p in (50, 99, 100)] if self.call_times_s.size \
            else [None] * 3
        return {"score": self.score, "uptime_s": self.uptime_s, "duration_s": self.duration_s,
                "swingups": self.swingups, "segments": int(self.segment_uptimes_s.size),
                "segment_uptimes_s": self.segment_uptimes_s.tolist(),
                "time_to_up_s": [None if math.isnan(t) else t for t in self.time_to_up_s.tolist()],
                "call_time_p50_ms": ms[0], "call_time_p99_ms": ms[1], "call_time_max_ms": ms[2]}


def _segments(times: np.ndarray, up: np.ndarray, bounds: list[tuple[int, int]]) -> tuple[np.ndarray, int]:
    """Time to up of each segment (sample bounds ``(s, e)``) and how many are swing-ups."""
    time_to_up, swingups = [], 0
    for s, e in bounds:
        down = np.flatnonzero(~up[s:e + 1])
        first_up = s if down.size == 0 else s + int(down[-1]) + 1  # the final run of samples above the line
        if first_up > e:
            time_to_up.append(math.nan)
            continue
        time_to_up.append(float(times[first_up] - times[s]))
        length = times[e] - times[s]
        swingups += bool(length > 0.0 and times[e] - times[first_up] >= min(SWINGUP_HOLD_S, length) - 1e-9)
    return np.array(time_to_up, dtype=float), swingups


def simulate_global_protocol(controller: Any, true_parameters: PendubotParameters, resets: GlobalResets, *,
                             dt: float = 0.002, actuated_joint: int = 0,
                             x0: tuple[float, float, float, float] | np.ndarray = (0.0, 0.0, 0.0, 0.0)
                             ) -> GlobalSwingUpResult:
    """Run a DFKI-style controller through one global-protocol run on the true double pendulum.

    ``controller.init_()`` once; at each step ``t_k = k dt`` outside a reset window the torque is
    ``controller.get_control_output_(x_k, t_k)`` (actuated entry clipped at ±``torque_limit``, passive entry 0),
    inside one the reset PID of the module docstring on both joints; then one RK4 step with that torque held.

    Parameters
    ----------
    controller : object
        Has ``init_()`` and ``get_control_output_(x, t)`` returning a ``(2,)`` torque [N·m] for the state
        ``x = (q1, q2, q̇1, q̇2)`` [rad, rad/s] at time ``t`` [s] (e.g. a ``DfkiPendubotController``).
    true_parameters : PendubotParameters
        The simulated robot (its ``torque_limit`` bounds the actuated joint and each joint of the reset PID).
    resets : GlobalResets
        The schedule; its ``duration_s`` is the run's and must be a whole number of steps.
    dt : float
        Step of the plant and the controller [s], > 0 and at most ``resets.reset_duration_s``.
    actuated_joint : int
        The controller's joint: 0 = the shoulder (the Pendubot), 1 = the elbow (the acrobot).
    x0 : array_like
        ``(4,)`` initial state [rad, rad, rad/s, rad/s]; default at rest hanging down.

    Returns
    -------
    GlobalSwingUpResult
        The record and its scores.

    Raises
    ------
    ValueError
        For a controller without those methods, or whose output at some ``t`` is not a finite ``(2,)`` torque
        (naming ``t``); a wrong type or value of another argument; a state that becomes non-finite.
    """
    o = "simulate_global_protocol"
    if not all(callable(getattr(controller, name, None)) for name in ("init_", "get_control_output_")):
        raise v.fail(o, "controller", "an object with init_() and get_control_output_(x, t) (a DFKI controller)",
                     type(controller).__name__)
    params = v.instance(o, "true_parameters", true_parameters, PendubotParameters)
    schedule = v.instance(o, "resets", resets, GlobalResets)
    dt = v.positive(o, "dt", dt, unit="s")
    if dt > schedule.reset_duration_s:
        raise v.fail(o, "dt", f"at most resets.reset_duration_s = {schedule.reset_duration_s:g} s", dt)
    steps = round(schedule.duration_s / dt)
    if steps < 1 or abs(steps * dt - schedule.duration_s) > 1e-9 * schedule.duration_s:
        raise v.fail(o, "dt", f"a step that divides resets.duration_s = {schedule.duration_s:g} s", dt)
    actuated = v.integer(o, "actuated_joint", actuated_joint, 0, 1)
    x = np.array(v.real_tuple(o, "x0", x0, size=4))
    model = PendubotDynamics(params, actuated_joint=0)  # (M11, M12, M22), (n1, n2) in joint order
    limit, m = params.torque_limit, schedule.times.shape[0]

    times = np.arange(steps + 1) * dt
    states, torques, controlled = np.empty((steps + 1, 4)), np.zeros((steps + 1, 2)), np.zeros(steps + 1, bool)
    window = np.full((m, 2), steps, dtype=int)  # first PID step, first step after (the hand-back sample)
    call_times: list[float] = []
    states[0], pid, current = x, None, None
    controller.init_()
    for k in range(steps):
        t = float(times[k])
        i = schedule.reset_index(t)
        if i is not None:
            if i != current:
                if current is not None:  # windows back to back: the previous one ends here
                    window[current, 1] = k
                pid, current, window[i, 0] = _ResetPid(schedule.states[i, :2], dt, limit, model), i, k
            tau = pid.torque(x)
        else:
            if current is not None:
                window[current, 1], current = k, None
            start = time.perf_counter()
            out = controller.get_control_output_(x.copy(), t)
            call_times.append(time.perf_counter() - start)
            try:
                u = np.asarray(out, dtype=float)
            except (TypeError, ValueError):
                u = None
            if u is None or u.shape != (2,) or not np.isfinite(u).all():
                raise v.fail(o, "controller", f"a finite (2,) torque from get_control_output_ at t = {t:.9g} s", out)
            tau = np.zeros(2)
            tau[actuated] = np.clip(u[actuated], -limit, limit)
            controlled[k] = True
        torques[k] = tau
        x = _rk4(model, x, tau, dt)
        if not np.isfinite(x).all():
            raise ValueError(f"{o}: the state became non-finite at t = {times[k + 1]:.9g} s (dt = {dt:g} s too "
                             "large for this motion?)")
        states[k + 1] = x

    l1, l2 = params.l1, params.l2
    tip = -l1 * np.cos(states[:, 0]) - l2 * np.cos(states[:, 0] + states[:, 1])
    up = tip > UPTIME_HEIGHT_FRACTION * (l1 + l2)
    bounds = list(zip([0, *window[:, 1]], [*window[:, 0], steps], strict=True))

    def part(s: int, e: int) -> float:
        return uptime_s(times[s:e + 1], states[s:e + 1], l1, l2) if e > s else 0.0

    time_to_up, swingups = _segments(times, up, bounds)
    arrays = {"times": times, "states": states, "torques": torques, "controlled": controlled,
              "reset_times": schedule.times.copy(), "reset_states": schedule.states.copy(),
              "reset_windows_s": times[window], "hand_back_states": states[window[:, 1]],
              "segment_bounds_s": times[np.array(bounds, dtype=int).reshape(-1, 2)],
              "segment_uptimes_s": np.array([part(s, e) for s, e in bounds]),
              "reset_uptimes_s": np.array([part(s, e) for s, e in window]), "time_to_up_s": time_to_up,
              "call_times_s": np.array(call_times)}
    for array in arrays.values():
        array.setflags(write=False)
    return GlobalSwingUpResult(**arrays, uptime_s=uptime_s(times, states, l1, l2), swingups=swingups,
                               score=uptime_score(times, states, l1, l2, duration_s=schedule.duration_s),
                               duration_s=schedule.duration_s)


def run_global_swingup(policy: SwingUpPolicy, true_parameters: PendubotParameters | None = None, resets: int = 15,
                       duration_s: float = 60.0, seed: int = 0, *, learn_online: bool = True) -> GlobalSwingUpResult:
    """A swing-up policy through the global protocol, behind DFKI's controller interface.

    A :class:`~fl_drake.interfaces.DfkiPendubotController` at the policy's period (the plan starts at t = 0 from
    hanging; after a reset it restarts from the measured state: with a plan library,
    :func:`~fl_drake.experiments.any_start_policy`, it enters a library plan that passes near or goes home first;
    without one the plan's clock runs on and the goal LQR is all it has) in
    :func:`simulate_global_protocol`, resets :func:`~fl_drake.analysis.uptime.draw_global_resets` ``(seed, resets,
    duration_s)``: ``GlobalPolicyTestingControllerV2``'s model (module docstring: a 0.2-s gravity-compensated point
    PID on both joints toward random positions). The interface outputs an acrobot policy's torque as ``(0, τ2)``.

    Parameters
    ----------
    policy : SwingUpPolicy
        The policy (a Pendubot's or an acrobot's, ``policy.actuated_joint``).
    true_parameters : PendubotParameters, optional
        The simulated robot; None = ``policy.learned_on``, else its nominal model.
    resets : int
        Number of resets, >= 1 (benchmark: 15).
    duration_s : float
        Duration of the run [s], > 0, a whole number of the policy's periods (benchmark: 60).
    seed : int
        Seed of the reset schedule, >= 0.
    learn_online : bool
        Keep learning ε_a during the run (False = the policy's ε_a frozen).

    Returns
    -------
    GlobalSwingUpResult
        The record and its scores (``summary()`` for JSON).
    """
    from fl_drake.experiments.pendubot_policy import SwingUpPolicy
    from fl_drake.interfaces.dfki import DfkiPendubotController

    o = "run_global_swingup"
    v.instance(o, "policy", policy, SwingUpPolicy)
    v.instance(o, "true_parameters", true_parameters, PendubotParameters, optional=True)
    schedule = draw_global_resets(v.integer(o, "seed", seed, 0), v.integer(o, "resets", resets, 1),
                                  v.positive(o, "duration_s", duration_s, unit="s"))
    true = true_parameters or policy.learned_on or policy.nominal_parameters
    dt = policy.settings.period_s
    controller = DfkiPendubotController(policy, dt, learn_online=v.boolean(o, "learn_online", learn_online))
    return simulate_global_protocol(controller, true, schedule, dt=dt, actuated_joint=policy.actuated_joint)
