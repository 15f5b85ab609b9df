"""A sampled plan with its feedback gains, interpolated in time (numpy only): :class:`SampledFeedback`.

Shared by :class:`~fl_drake.controller.TrajectoryStabilizer` (one plan) and
:class:`~fl_drake.controller.LibraryStabilizer` (a library of plans entered at any of their samples).
"""

from __future__ import annotations

import numpy as np

__all__ = ["SampledFeedback", "check_schedule_arrays", "wrap_angle"]


def wrap_angle(angle: np.ndarray) -> np.ndarray:
    """Wrap angles [rad] to (−π, π] elementwise.

    Parameters
    ----------
    angle : numpy.ndarray or float
        Angles [rad], any shape.
    """
    return np.pi - np.mod(np.pi - np.asarray(angle, dtype=float), 2.0 * np.pi)


def check_schedule_arrays(times: np.ndarray, states: np.ndarray, commands: np.ndarray, gains: np.ndarray,
                          prefix: str = "") -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validate and convert a plan's arrays; ``ValueError`` naming ``prefix + name`` on a wrong shape or value."""
    times = np.asarray(times, dtype=float).ravel()
    if times.size < 2 or not np.all(np.diff(times) > 0):
        raise ValueError(f"{prefix}times: expected >= 2 strictly increasing values, received {times.size} values")
    states = np.asarray(states, dtype=float)
    if states.ndim != 2 or states.shape[0] != times.size or states.shape[1] % 2:
        raise ValueError(f"{prefix}states: expected shape ({times.size}, 2n), received {states.shape}")
    nx = states.shape[1]
    commands = np.asarray(commands, dtype=float)
    if commands.ndim == 1:
        commands = commands[:, None]
    if commands.shape[0] != times.size:
        raise ValueError(f"{prefix}commands: expected shape ({times.size}, m), received {commands.shape}")
    m = commands.shape[1]
    gains = np.asarray(gains, dtype=float)
    if gains.shape != (times.size, m, nx):
        raise ValueError(f"{prefix}gains: expected shape {(times.size, m, nx)}, received {gains.shape}")
    for name, arr in (("states", states), ("commands", commands), ("gains", gains)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{prefix}{name}: expected finite values, received non-finite entries")
    return times, states, commands, gains


class SampledFeedback:
    """x_d(τ), u_d(τ), K(τ) of one plan, linear between its samples, and u = u_d − K e (wrapped position errors).

    Parameters
    ----------
    times, states, commands, gains : numpy.ndarray
        ``(N,)`` [s] from the plan's start, ``(N, 2n)``, ``(N, m)``, ``(N, m, 2n)`` (checked by the caller).
    velocity_lag_s : float
        δ ≥ 0 [s]: the reference velocity is the plan's at τ − δ (the estimate's lag).
    """

    def __init__(self, times: np.ndarray, states: np.ndarray, commands: np.ndarray, gains: np.ndarray,
                 velocity_lag_s: float = 0.0) -> None:
        self.times, self.states, self.commands, self.gains = times, states, commands, gains
        self.velocity_lag_s = float(velocity_lag_s)
        self._nq = states.shape[1] // 2

    @property
    def end_time(self) -> float:
        """The plan's last sample time [s]."""
        return float(self.times[-1])

    def _lerp(self, t: float, arrays: tuple[np.ndarray, ...]) -> tuple[np.ndarray, ...]:
        times = self.times
        i = min(max(int(times.searchsorted(t, side="right")) - 1, 0), times.size - 2)  # (np.clip: 10× the cost)
        s = min(max((t - times[i]) / (times[i + 1] - times[i]), 0.0), 1.0)
        return tuple((1.0 - s) * a[i] + s * a[i + 1] for a in arrays)

    def interpolate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_ref, u_d, K) at plan time ``t`` [s] (held at the ends); x_ref's velocity is taken at t − δ."""
        state, command, gain = self._lerp(t, (self.states, self.commands, self.gains))
        if self.velocity_lag_s > 0.0:
            state[self._nq:] = self._lerp(t - self.velocity_lag_s, (self.states[:, self._nq:],))[0]
        return state, command, gain

    def reference_samples(self) -> np.ndarray:
        """``(N, 2n)`` the reference at every sample time (velocities at t − δ, as :meth:`interpolate`)."""
        if self.velocity_lag_s <= 0.0:
            return self.states.copy()
        out = self.states.copy()
        lagged = np.clip(self.times - self.velocity_lag_s, self.times[0], self.times[-1])
        for j in range(self._nq, self.states.shape[1]):
            out[:, j] = np.interp(lagged, self.times, self.states[:, j])
        return out


def feedback_command(x_ref: np.ndarray, u_ref: np.ndarray, gain: np.ndarray, x: np.ndarray) -> np.ndarray:
    """u = u_ref − K (x − x_ref) with the position half of the error wrapped to (−π, π]."""
    error = np.asarray(x, dtype=float) - x_ref
    nq = error.size // 2
    error[:nq] = wrap_angle(error[:nq])
    return u_ref - gain @ error
