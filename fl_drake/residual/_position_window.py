"""The finite-difference estimator's memory and per-tick arithmetic (numpy only, no LeafSystem).

Private module: its public names are those of :mod:`fl_drake.residual.finite_difference`, which re-exports them and
states the estimates (backward difference or causal FIR velocity, central or Savitzky–Golay sample) and their timing.

* :func:`shift_history` -- the step-indexed sample history (the layout of a one-field
  :class:`~fl_drake.residual.step_records.StepRecords`), shared by the estimator's window and the encoder's delay line;
* :class:`PositionWindow` -- the memory and the per-tick estimate, sample and flag of the systems that estimate;
* :func:`check_velocity_weights` -- the checked causal velocity FIR weights.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from fl_drake import _validation as v
from fl_drake._sampling import shift_history
from fl_drake.config.estimation import EstimatorConfig
from fl_drake.config.sensing import fir_weights

__all__ = ["PositionWindow", "check_velocity_weights", "shift_history"]


class PositionWindow:
    """The estimator's memory and per-tick arithmetic (numpy only), shared by the systems that estimate.

    Memory (one discrete-state vector, :func:`shift_history`): ``[k_held, n_held, q_k, q_{k-1}, ..., q_{k-H+1}]`` --
    the step index of the newest stored sample, the number of valid samples, then H positions newest first. At a
    tick, :meth:`tick` writes into one buffer ``[k, count, window (H, n), (q, q̇)_k (2n), sample (3n), valid (1)]``:
    the memory after this tick's shift, then the estimate, the a-posteriori sample and its flag (see
    :mod:`fl_drake.residual.finite_difference`).

    Parameters
    ----------
    num_positions : int
        n.
    config : EstimatorConfig
        Central differences or a Savitzky–Golay window.
    period_s : float
        Sampling period Tc [s].
    velocity_weights : array_like, optional
        Causal FIR weights [1/s] of the estimate's velocity, newest first (:func:`check_velocity_weights`); None =
        the backward difference. The memory keeps ``H = max(history_length, w)`` positions.
    """

    def __init__(self, num_positions: int, config: EstimatorConfig, period_s: float,
                 velocity_weights: np.ndarray | None = None) -> None:
        self._n, self._config, self._period = num_positions, config, period_s
        self._velocity = check_velocity_weights("PositionWindow", velocity_weights, period_s)
        self._taps = self._velocity.size
        self._history = max(config.history_length, self._taps)
        weights = fir_weights(config, period_s)
        self._weights = np.hstack([weights, np.zeros((3, self._history - weights.shape[1]))])
        n, s = num_positions, 2 + self._history * num_positions
        self.state_size = s  # length of the memory vector
        self.tick_size = s + 5 * n + 1  # length of the buffer tick() fills
        self.state_slice, self.estimate_slice = slice(0, s), slice(s, s + 2 * n)
        self.sample_slice, self.valid_slice = slice(s + 2 * n, s + 5 * n), slice(s + 5 * n, s + 5 * n + 1)

    @property
    def weights(self) -> np.ndarray:
        """(3, H) FIR weights of the sample (newest first), a copy."""
        return self._weights.copy()

    @property
    def velocity_weights(self) -> np.ndarray:
        """(w,) FIR weights of the estimate's velocity [1/s] (newest first), a copy."""
        return self._velocity.copy()

    def initial(self) -> np.ndarray:
        """The empty memory (no sample)."""
        return np.concatenate([[-1.0, 0.0], np.zeros(self._history * self._n)])

    def tick(self, held: np.ndarray, k: int, measured: Callable[[], np.ndarray], out: np.ndarray) -> None:
        """Fill the tick buffer of step ``k``.

        Parameters
        ----------
        held : numpy.ndarray
            The memory (``state_size``) before this tick's shift.
        k : int
            Current step index.
        measured : callable
            Returns the ``(n,)`` measurement of step k; called (once) only if ``held`` does not store step k yet.
        out : numpy.ndarray
            ``(tick_size,)`` buffer: the memory after the shift, the estimate, the sample and its flag.
        """
        n, h, s = self._n, self._history, self.state_size
        count = shift_history(held, k, measured, out, h)
        window = out[2:s]
        estimate = out[s: s + 2 * n]
        estimate[:n] = window[:n]
        if count >= self._taps > 2:
            np.dot(self._velocity, window[:self._taps * n].reshape(self._taps, n), out=estimate[n:])
        elif count >= 2:
            np.subtract(window[:n], window[n: 2 * n], out=estimate[n:])
            estimate[n:] *= 1.0 / self._period
        else:
            estimate[n:] = 0.0
        sample = out[s + 2 * n: s + 5 * n]
        if count < self._config.history_length:
            sample[:] = 0.0
            out[s + 5 * n] = 0.0
        else:
            np.dot(self._weights, window.reshape(h, n), out=sample.reshape(3, n))
            out[s + 5 * n] = 1.0


def check_velocity_weights(owner: str, weights: object, period_s: float) -> np.ndarray:
    """Causal velocity FIR weights (newest first, w >= 2, exact on constants: Σc = 0 and on ramps: Σ −i c_i Tc = 1).

    Parameters
    ----------
    owner : str
        The caller's name (for the error message).
    weights : array_like or None
        The weights [1/s]; None = the backward difference ``(1/Tc, −1/Tc)``.
    period_s : float
        Sampling period Tc [s].
    """
    if weights is None:
        return np.array([1.0, -1.0]) / period_s
    try:
        c = np.array(weights, dtype=float).ravel()
    except (TypeError, ValueError):
        raise v.fail(owner, "velocity_weights", "None or >= 2 finite weights", weights) from None
    ages = np.arange(c.size)
    if c.size < 2 or not np.isfinite(c).all() or abs(c.sum()) * period_s > 1e-9 or \
            abs(-(ages * c).sum() * period_s - 1.0) > 1e-9:
        raise v.fail(owner, "velocity_weights", "None or >= 2 finite weights, newest first, with Σc = 0 and "
                     "−Σ i c_i Tc = 1 (exact on ramps)", weights)
    return c
