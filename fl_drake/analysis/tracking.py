"""Metrics of a tracking run around a change (e.g. the iiwa payload experiment): moving RMS, recovery time, peak.

Every metric works on the **error norm** ``‖e_k‖₂``, the Euclidean norm over joints of the ``(N, n)`` error at
sample ``k``. Windows are closed intervals of time on the record's own samples (a 1e-9 s tolerance absorbs rounding
in accumulated sample times); the RMS over a window is ``sqrt(mean_k ‖e_k‖²)`` over the samples inside it.

Why the recovery test looks *forward*: a trailing window ``[t − w, t]`` still contains the transient for a whole
window after the error has settled, so a trailing recovery time lags the actual recovery by up to ``w`` and grows with
the chosen window. The forward window ``[t, t + w]`` asks instead "does the error stay small for a window from ``t``
on?", which holds as soon as the transient is over: the time reported is when recovery happens, and the window only
requires it to last (a single sample dipping below the threshold inside an oscillation does not count).
"""

from __future__ import annotations

import numpy as np

from fl_drake._validation import boolean, positive, real
from fl_drake.analysis._arrays import fail_array, float_array

__all__ = ["moving_rms", "peak_after", "recovery_time"]

_TOL = 1e-9
"""Tolerance on sample times [s]."""


def _record(owner: str, times: object, error: object) -> tuple[np.ndarray, np.ndarray]:
    """Validated times ``(N,)`` and error norm ``(N,)``."""
    t = float_array(owner, "times", times, "a finite, strictly increasing (N,) array [s], N >= 2")
    if t.ndim != 1 or t.shape[0] < 2 or np.any(np.diff(t) <= 0.0):
        received = f"an array of shape {t.shape}" if t.ndim != 1 or t.shape[0] < 2 else "a non-increasing array"
        raise fail_array(owner, "times", "a finite, strictly increasing (N,) array [s], N >= 2", received)
    n = t.shape[0]
    e = float_array(owner, "error", error, f"a finite ({n}, n_joints) or ({n},) array")
    if e.ndim == 1:
        e = e[:, None]
    if e.ndim != 2 or e.shape[0] != n or e.shape[1] == 0:
        raise fail_array(owner, "error", f"a finite ({n}, n_joints) or ({n},) array", f"an array of shape {e.shape}")
    return t, np.linalg.norm(e, axis=1)


def _window_rms(norm: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """RMS of ``norm[lo:hi]`` for each pair (``hi > lo``), by cumulative sums of squares."""
    cumulative = np.concatenate(([0.0], np.cumsum(norm**2)))
    mean_square = (cumulative[hi] - cumulative[lo]) / (hi - lo)
    return np.sqrt(np.maximum(mean_square, 0.0))


def _moving(t: np.ndarray, norm: np.ndarray, window: float, forward: bool) -> np.ndarray:
    k = np.arange(t.shape[0])
    if forward:
        lo, hi = k, np.searchsorted(t, t + window + _TOL, side="right")
        complete = t + window <= t[-1] + _TOL
    else:
        lo, hi = np.searchsorted(t, t - window - _TOL, side="left"), k + 1
        complete = t - window >= t[0] - _TOL
    out = _window_rms(norm, lo, hi)
    out[~complete] = np.nan
    return out


def moving_rms(times: object, error: object, window_s: float, forward: bool = True) -> np.ndarray:
    """RMS of the error norm over a moving window at every sample.

    Parameters
    ----------
    times : array_like
        ``(N,)`` strictly increasing sample times [s].
    error : array_like
        ``(N, n)`` tracking error per sample and joint (``(N,)`` is one joint) [rad or any unit].
    window_s : float
        Window length ``w`` [s], > 0.
    forward : bool
        True: the window at ``t_k`` is ``[t_k, t_k + w]``; False: the trailing ``[t_k − w, t_k]``.

    Returns
    -------
    numpy.ndarray
        ``(N,)`` RMS of ``‖e‖`` per window (unit of ``error``); NaN where the window reaches past the record.
    """
    owner = "moving_rms"
    t, norm = _record(owner, times, error)
    window = positive(owner, "window_s", window_s, unit="s")
    return _moving(t, norm, window, boolean(owner, "forward", forward))


def _change_time(owner: str, t: np.ndarray, change_time_s: object) -> float:
    return real(owner, "change_time_s", change_time_s, float(t[0]), float(t[-1]), unit="s")


def recovery_time(times: object, error: object, change_time_s: float, window_s: float,
                  pre_value: float | None = None, factor: float = 2.0) -> float | None:
    """Time after a change until the error norm stays within ``factor`` times its pre-change RMS for a window.

    The pre-change value (unless given) is the RMS of ``‖e‖`` over the samples in ``[c − w, c)``; the recovery time is
    ``t_k − c`` for the first sample ``t_k >= c`` whose forward window ``[t_k, t_k + w]`` (complete, inside the
    record) has an RMS ``<= factor · pre_value``. See the module docstring for why the window looks forward.

    Parameters
    ----------
    times : array_like
        ``(N,)`` strictly increasing sample times [s].
    error : array_like
        ``(N, n)`` tracking error per sample and joint (``(N,)`` is one joint).
    change_time_s : float
        Time ``c`` of the change (e.g. the payload attaching), within the record [s].
    window_s : float
        Window length ``w`` of the pre-change RMS and of the forward test [s], > 0.
    pre_value : float or None
        Pre-change RMS to compare with (unit of ``error``, >= 0); None computes it over ``[c − w, c)``, which must
        lie inside the record.
    factor : float
        Recovery threshold as a multiple of ``pre_value``, > 0.

    Returns
    -------
    float or None
        Recovery time ``t_k − c`` [s], or None if no sample with a complete forward window qualifies.
    """
    owner = "recovery_time"
    t, norm = _record(owner, times, error)
    change = _change_time(owner, t, change_time_s)
    window = positive(owner, "window_s", window_s, unit="s")
    scale = positive(owner, "factor", factor)
    if pre_value is None:
        if change - window < t[0] - _TOL:
            raise ValueError(f"{owner}.window_s: expected the pre-change window [c − w, c) = "
                             f"[{change - window:g}, {change:g}) s inside the record starting at {t[0]:g} s, "
                             f"received {window_s!r}")
        inside = (t >= change - window - _TOL) & (t < change - _TOL)
        if not np.any(inside):
            raise ValueError(f"{owner}.window_s: expected a pre-change window [c − w, c) holding samples, "
                             f"received {window_s!r}")
        reference = float(np.sqrt(np.mean(norm[inside] ** 2)))
    else:
        reference = positive(owner, "pre_value", pre_value, allow_zero=True)
    forward = _moving(t, norm, window, forward=True)
    candidates = np.flatnonzero((t >= change - _TOL) & np.isfinite(forward) & (forward <= scale * reference))
    if candidates.size == 0:
        return None
    return float(t[candidates[0]] - change)


def peak_after(times: object, error: object, change_time_s: float) -> float:
    """Largest error norm ``‖e_k‖`` over the samples with ``t_k >= change_time_s``.

    Parameters
    ----------
    times : array_like
        ``(N,)`` strictly increasing sample times [s].
    error : array_like
        ``(N, n)`` tracking error per sample and joint (``(N,)`` is one joint).
    change_time_s : float
        Time of the change, within the record [s].

    Returns
    -------
    float
        Peak error norm after the change (unit of ``error``).
    """
    owner = "peak_after"
    t, norm = _record(owner, times, error)
    change = _change_time(owner, t, change_time_s)
    return float(np.max(norm[t >= change - _TOL]))
