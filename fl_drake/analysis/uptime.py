"""Score and reset schedule of the RealAIGym / DFKI global protocol ("v3", ICRA 2025 competition).

The protocol (``/work/shared/reference/benchmarks.md`` §1): a 60-s run from hanging; at 15 random times the
controller is switched off for 0.2 s while the pendulum is sent to a random configuration; the score is the
fraction of the run during which the end effector is above the line ``h = 0.9 (l1 + l2)`` (0.45 m on the DFKI
geometry ``l1 + l2 = 0.5`` m, origin at the shoulder mount). Every detail the notes leave open was read in
``dfki-ric-underactuated-lab/double_pendulum`` (never copied):

- Uptime — ``src/python/double_pendulum/analysis/leaderboard.py::get_uptime`` (method ``"height"``, height 0.9):
  tip height ``y = −l1 cos q1 − l2 cos(q1 + q2)`` (``model/plant.py`` forward kinematics, ``q2`` relative),
  *strictly* above ``0.9 (l1 + l2)``; each sample ``k`` is weighted by ``T[k] − T[k−1]`` (``diff(T, prepend=0)``),
  i.e. it stands for the interval that *ends* at it. The v3 score (same file, ``score_version == "v3"``, and
  ``leaderboard/pendubot/simulation_v3/calculate_leaderboard_score.py``) is that uptime divided by
  ``t_final = 60`` s. :func:`uptime_s` uses the same weighting; :func:`uptime_score` divides by the record's span
  ``T[-1] − T[0]`` unless ``duration_s`` is given (the benchmark's 2-ms record ends at 59.998 s, so pass
  ``duration_s=60`` to reproduce its number exactly; the difference is at most 1/30000).
- Reset schedule — ``src/python/double_pendulum/controller/global_policy_testing_controller.py``
  (``GlobalPolicyTestingControllerV2``) with ``n_disturbances=15``, ``t_max=60``, ``reset_length=0.2`` from
  ``calculate_leaderboard_score.py``: nominal times ``k · t_max / (n + 1)``, ``k = 1 … n`` (every 3.75 s), each
  shifted by an independent uniform jitter in ``[−1, 1)`` s; target positions uniform in ``[−π, π)``. It also draws
  target velocities (uniform in ``[−4π, 4π)``), but the point PID that performs the reset uses only the position
  errors, so :class:`GlobalResets` stores zero velocities.
- How the benchmark resets (for whoever simulates it): it does *not* set the state. From the first control step with
  ``t >= times[i]`` until its reset timer exceeds 0.2 s, the controller's output is replaced by a point PID (Kp 10,
  Ki 0.1, Kd 1, angle errors *not* wrapped: ``modulo_angles=False``, gravity compensation) toward the drawn
  positions on *both* joints, with 6 N·m on each (``mpar_nolim``); the plant then starts from wherever the PID left
  it. The uptime counts the whole run, reset windows included. It seeds numpy's global legacy generator;
  :func:`draw_global_resets` draws the same distributions from ``numpy.random.default_rng(seed)``, so its numbers
  are not the benchmark's.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from fl_drake._validation import fail, integer, positive, real
from fl_drake.analysis._arrays import fail_array, float_array

__all__ = [
    "GLOBAL_RESETS",
    "GLOBAL_RESET_DURATION",
    "GLOBAL_RESET_JITTER",
    "GLOBAL_T_FINAL",
    "GlobalResets",
    "draw_global_resets",
    "uptime_s",
    "uptime_score",
]

GLOBAL_T_FINAL = 60.0
"""Duration of a global-protocol run [s]."""
GLOBAL_RESETS = 15
"""Number of random resets in a run."""
GLOBAL_RESET_DURATION = 0.2
"""How long the controller is switched off at each reset [s]."""
GLOBAL_RESET_JITTER = 1.0
"""Half-width of the uniform jitter around each nominal reset time [s]."""
UPTIME_HEIGHT_FRACTION = 0.9
"""The threshold line, as a fraction of the full reach ``l1 + l2`` above the mount."""


def _uptime(owner: str, times: object, states: object, l1: object, l2: object,
            height_fraction: object) -> tuple[float, float]:
    """Validate a record; return (time above the line [s], record span T[-1] − T[0] [s])."""
    t = float_array(owner, "times", times, "a finite (N,) array [s], N >= 2", ndim=1)
    n = t.shape[0]
    if n < 2 or np.any(np.diff(t) <= 0.0):
        raise fail_array(owner, "times", "a strictly increasing (N,) array [s], N >= 2",
                         f"an array of {n} samples" if n < 2 else "an array that does not increase strictly")
    what = f"a finite ({n}, 4) array (q1, q2, q̇1, q̇2) or ({n}, >= 2) [rad, ...]"
    x = float_array(owner, "states", states, what, ndim=2)
    if x.shape[0] != n or x.shape[1] < 2:
        raise fail_array(owner, "states", what, f"shape {x.shape}")
    link1 = positive(owner, "l1", l1, unit="m")
    link2 = positive(owner, "l2", l2, unit="m")
    fraction = real(owner, "height_fraction", height_fraction, 0.0, 1.0, low_open=True)
    tip = -link1 * np.cos(x[:, 0]) - link2 * np.cos(x[:, 0] + x[:, 1])
    up = tip[1:] > fraction * (link1 + link2)        # strict, as the benchmark; sample k covers (T[k-1], T[k]]
    return float(np.sum(np.diff(t)[up])), float(t[-1] - t[0])


def uptime_s(times: object, states: object, l1: float, l2: float,
             height_fraction: float = UPTIME_HEIGHT_FRACTION) -> float:
    """Time during which the end effector is strictly above the line ``height_fraction · (l1 + l2)`` [s].

    The tip height above the mount is ``−l1 cos q1 − l2 cos(q1 + q2)`` (angles from hanging down, ``q2`` relative
    to link 1). Sample ``k >= 1`` stands for the interval ``(times[k−1], times[k]]`` that ends at it, so uneven
    steps are weighted by their length: this is the benchmark's ``Σ diff(T, prepend=0)[up]``, exact for a record
    starting at 0 (sample 0 carries no time). Example: ``times = (0, 0.5, 0.6, 2, 3)`` with only samples 2 and 3
    up gives ``0.1 + 1.4 = 1.5`` s.

    Parameters
    ----------
    times : array_like
        ``(N,)`` strictly increasing sample times [s], ``N >= 2``.
    states : array_like
        ``(N, 4)`` states ``(q1, q2, q̇1, q̇2)`` [rad, rad, rad/s, rad/s], or ``(N, >= 2)``; only ``q1, q2`` are used.
    l1 : float
        Length of link 1 (shoulder to elbow) [m], > 0.
    l2 : float
        Length of link 2 (elbow to tip) [m], > 0.
    height_fraction : float
        Threshold line as a fraction of ``l1 + l2``, in ``(0, 1]`` (benchmark: 0.9, i.e. 0.45 m for 0.2 + 0.3 m).

    Returns
    -------
    float
        Time above the line [s], in ``[0, times[-1] − times[0]]``.
    """
    return _uptime("uptime_s", times, states, l1, l2, height_fraction)[0]


def uptime_score(times: object, states: object, l1: float, l2: float,
                 height_fraction: float = UPTIME_HEIGHT_FRACTION, *, duration_s: float | None = None) -> float:
    """Global-protocol (v3) score: the fraction of the run during which the end effector is above the line.

    :func:`uptime_s` divided by the record's span ``times[-1] − times[0]``, or by ``duration_s`` if given. The
    benchmark divides by ``t_final = 60`` s a record whose last sample is at 59.998 s: pass ``duration_s=60`` to
    reproduce its number exactly.

    Parameters
    ----------
    times : array_like
        ``(N,)`` strictly increasing sample times [s], ``N >= 2``.
    states : array_like
        ``(N, 4)`` states ``(q1, q2, q̇1, q̇2)`` [rad, rad, rad/s, rad/s], or ``(N, >= 2)``; only ``q1, q2`` are used.
    l1 : float
        Length of link 1 (shoulder to elbow) [m], > 0.
    l2 : float
        Length of link 2 (elbow to tip) [m], > 0.
    height_fraction : float
        Threshold line as a fraction of ``l1 + l2``, in ``(0, 1]`` (benchmark: 0.9).
    duration_s : float or None
        Normaliser [s], at least the record's span; None (default) uses the span.

    Returns
    -------
    float
        Score in ``[0, 1]``.
    """
    owner = "uptime_score"
    up, span = _uptime(owner, times, states, l1, l2, height_fraction)
    if duration_s is None:
        return up / span
    duration = positive(owner, "duration_s", duration_s, unit="s")
    if duration < span * (1.0 - 1e-12):
        raise fail(owner, "duration_s", f"None or a duration >= the record's span {span:g} s", duration_s)
    return up / duration


@dataclasses.dataclass(frozen=True)
class GlobalResets:
    """Reset schedule of one global-protocol run (see :func:`draw_global_resets`).

    At ``times[i]`` the controller is switched off for ``reset_duration_s`` while the pendulum is sent to
    ``states[i]``. The arrays are read-only.

    Attributes
    ----------
    times : numpy.ndarray
        ``(resets,)`` increasing reset times in ``(0, duration_s)`` [s].
    states : numpy.ndarray
        ``(resets, 4)`` reset states ``(q1, q2, q̇1, q̇2)``: positions in ``[−π, π]``, zero velocities
        [rad, rad, rad/s, rad/s].
    reset_duration_s : float
        How long the controller is off at each reset [s], > 0.
    duration_s : float
        Duration of the run [s], > 0.
    """

    times: np.ndarray
    states: np.ndarray
    reset_duration_s: float = GLOBAL_RESET_DURATION
    duration_s: float = GLOBAL_T_FINAL

    def __post_init__(self) -> None:
        owner = "GlobalResets"
        duration = positive(owner, "duration_s", self.duration_s, unit="s")
        length = positive(owner, "reset_duration_s", self.reset_duration_s, unit="s")
        t = float_array(owner, "times", self.times, "a finite (M,) array [s]", ndim=1)
        m = t.shape[0]
        slack = 1e-9 * duration                      # rounding of k · spacing ± jitter at the limit
        if np.any(np.diff(t) < length - slack) or (m and (t[0] < 0.0 or t[-1] + length > duration + slack)):
            raise fail_array(owner, "times", f"increasing times >= 0 s, {length:g} s apart, each window ending "
                             f"by duration_s = {duration:g} s", repr(self.times))
        x = float_array(owner, "states", self.states, f"a finite ({m}, 4) array (q1, q2, q̇1, q̇2)", ndim=2)
        if x.shape != (m, 4):
            raise fail_array(owner, "states", f"a finite ({m}, 4) array (q1, q2, q̇1, q̇2)", f"shape {x.shape}")
        t.setflags(write=False)
        x.setflags(write=False)
        object.__setattr__(self, "times", t)
        object.__setattr__(self, "states", x)
        object.__setattr__(self, "reset_duration_s", length)
        object.__setattr__(self, "duration_s", duration)

    def reset_index(self, t: float) -> int | None:
        """Index of the reset whose window ``[times[i], times[i] + reset_duration_s)`` contains ``t``, else None.

        Parameters
        ----------
        t : float
            Time [s].
        """
        now = real("GlobalResets.reset_index", "t", t, unit="s")
        i = int(np.searchsorted(self.times, now, side="right")) - 1
        if i >= 0 and now < self.times[i] + self.reset_duration_s:
            return i
        return None


def draw_global_resets(seed: int, resets: int = GLOBAL_RESETS, duration_s: float = GLOBAL_T_FINAL,
                       jitter_s: float = GLOBAL_RESET_JITTER,
                       reset_duration_s: float = GLOBAL_RESET_DURATION) -> GlobalResets:
    """Draw the reset schedule of a global-protocol run as the benchmark draws it.

    With ``s = duration_s / (resets + 1)`` (3.75 s by default): ``times[k−1] = k s + U[−jitter_s, jitter_s)``,
    ``k = 1 … resets``, independently; positions ``q1, q2 ~ U[−π, π)`` independently; velocities 0. The spacing is
    required to satisfy ``s − 2 jitter_s >= reset_duration_s``, so the times are increasing, consecutive resets are
    at least ``s − 2 jitter_s`` apart (1.75 s by default), and each window lies in ``(0, duration_s)``. Draws come
    from ``numpy.random.default_rng(seed)`` (times first, then positions): the same seed gives the same schedule.

    Parameters
    ----------
    seed : int
        Seed of the random generator, >= 0.
    resets : int
        Number of resets, >= 1 (benchmark: 15).
    duration_s : float
        Duration of the run [s], > 0 (benchmark: 60).
    jitter_s : float
        Half-width of the uniform jitter around each nominal time [s], >= 0 (benchmark: 1).
    reset_duration_s : float
        How long the controller is off at each reset [s], > 0 (benchmark: 0.2).

    Returns
    -------
    GlobalResets
        The drawn times and states.
    """
    owner = "draw_global_resets"
    rng = np.random.default_rng(integer(owner, "seed", seed, 0))
    n = integer(owner, "resets", resets, 1)
    duration = positive(owner, "duration_s", duration_s, unit="s")
    jitter = positive(owner, "jitter_s", jitter_s, allow_zero=True, unit="s")
    length = positive(owner, "reset_duration_s", reset_duration_s, unit="s")
    spacing = duration / (n + 1)
    if length > spacing:
        raise fail(owner, "reset_duration_s", f"at most duration_s / (resets + 1) = {spacing:g} s", reset_duration_s)
    if spacing - 2.0 * jitter < length:
        raise fail(owner, "jitter_s", f"at most (duration_s / (resets + 1) − reset_duration_s) / 2 = "
                   f"{(spacing - length) / 2.0:g} s (resets must not overlap)", jitter_s)
    times = spacing * np.arange(1, n + 1) + rng.uniform(-jitter, jitter, n)
    states = np.zeros((n, 4))
    states[:, :2] = rng.uniform(-math.pi, math.pi, (n, 2))
    return GlobalResets(times=times, states=states, reset_duration_s=length, duration_s=duration)
