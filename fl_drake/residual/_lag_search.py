"""Which extra pairing lag explains the measured accelerations: the online search of an unannounced delay (private).

A training pair needs the torque that produced the measured acceleration. A measurement delay the user did not
state shifts that torque by ``D`` unknown periods: the sample's q̈ of step ``j`` was produced by the torque of step
``j − D``. Paired with the wrong torque, the pairs teach the GP the wrong function, and the learned correction
makes the loop *worse* than the nominal one (measured on the iiwa: 0.04–0.31 rad final-period RMS with an
unannounced 2-ms delay, against 1.4e-3 with the delay stated).

:class:`LagSearch` scores each candidate extra lag ``d = 0 … D_max`` by how well the torque of step ``j − d``
explains the sample's acceleration: per joint, the normalised correlation of the step-to-step changes
``Δq̈_j = q̈_j − q̈_{j−1}`` and ``Δτ_{j−d} = τ_{j−d} − τ_{j−d−1}`` (first differences remove the slowly varying
trajectory, whose parts look alike at every small lag), with exponential forgetting of time constant
``memory_s``, averaged over the joints. The lag in use moves to the best candidate when that candidate's score
beats the score of the lag in use by ``margin`` (hysteresis, so that a smooth, well-tracked motion -- on which
every small lag scores alike and the lag hardly matters -- keeps the lag it has). Why this statistic:

* on a discrete plant ``q̈_j = M⁻¹(τ_j − n)``: a step change of the torque shows in the acceleration of the same
  step, and of no other, so the change correlates at the true lag;
* measured on the iiwa with an unannounced 2-ms delay, learned controller, over 0.05–0.3 s of the run: mean
  correlation 0.10, −0.37, **0.66**, −0.36, 0.10 at d = 0 … 4 (the loop oscillates at the wrong lag, and the
  oscillation is what gives the delay away); on a well-tracked run without delay all lags score alike.

The decision is re-made at every sample: deciding every 4th let a 5-ms loop (the LCM iiwa) learn 4 samples with
a lag whose trust was already stale, and those few wrong pairs spoilt the run (measured: 20–80× the error).
A switch needs the winner to be clear: ``margin`` above the lag in use and ``margin / 2`` above every other
candidate. Learning waits while the lag in use is not trusted -- fewer than ``0.2 · memory_s`` of samples, or a
candidate scoring more than ``margin / 2`` above it -- because pairs of the wrong lag make the correction blow up
within a few periods (measured: |ε| > 1000 N·m 10 ms into an iiwa run with an unannounced 5-ms delay). The
statistics start once the records of every candidate are held (``max_extra_lag`` + a few periods after a start):
the deeper the search, the later learning starts (measured on the iiwa with a *stated* 5-ms delay: a 40-period
search delayed learning by ~70 ms, into the nominal loop's drift, and the run ended at 0.21 rad against 3.4e-3
with a 10-period one).

The search state is one vector (held by the owning system's discrete state): ``[lag_in_use, count, trusted,
previous q̈ (n), S_aa (n), S_tt ((D+1)·n), S_at ((D+1)·n)]``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["LagSearch"]

_TINY = 1e-300
"""Added under the square root of the correlation's denominator: a joint without variation scores 0."""


class LagSearch:
    """Layout and update of the lag search's state vector (numpy only).

    Parameters
    ----------
    n : int
        Joints.
    max_extra : int
        Largest extra lag D_max [periods], >= 1.
    period_s : float
        Tc [s].
    memory_s : float
        Forgetting time constant of the statistics [s] (> 0); a switch needs ``memory_s`` of valid samples.
    margin : float
        Score margin of a switch, in (0, 2].
    """

    def __init__(self, n: int, max_extra: int, period_s: float, memory_s: float, margin: float) -> None:
        self._n, self._d = n, max_extra + 1
        self._forget = math.exp(-period_s / memory_s)
        self._min_count = int(math.ceil(0.2 * memory_s / period_s))
        self._margin = margin
        self._prev = slice(3, 3 + n)
        self._saa = slice(3 + n, 3 + 2 * n)
        tt = 3 + 2 * n
        self._stt = slice(tt, tt + self._d * n)
        self._sat = slice(tt + self._d * n, tt + 2 * self._d * n)
        self.size = tt + 2 * self._d * n

    def initial(self) -> np.ndarray:
        """The empty search (lag 0, no statistics)."""
        return np.zeros(self.size)

    @staticmethod
    def lag(state: np.ndarray) -> int:
        """The extra lag in use [periods]."""
        return int(round(state[0]))

    def scores(self, state: np.ndarray) -> np.ndarray:
        """(D_max + 1,) mean per-joint correlation of each candidate (0 where a joint has no variation)."""
        n, d = self._n, self._d
        denominator = np.sqrt(state[self._stt].reshape(d, n) * state[self._saa] + _TINY)
        return (state[self._sat].reshape(d, n) / denominator).mean(axis=1)

    @staticmethod
    def trusted(state: np.ndarray) -> bool:
        """Whether the lag in use may be learned with: the statistics span ``0.2 · memory_s`` and no candidate
        scores more than ``margin / 2`` above it (set by :meth:`update`)."""
        return state[2] > 0.5

    def restart(self, state: np.ndarray) -> None:
        """Forget the statistics (keep the lag in use, untrusted): a gap in the samples."""
        state[1:] = 0.0

    def update(self, state: np.ndarray, qddot: np.ndarray, torque_changes: np.ndarray) -> bool:
        """Add one sample in place and move the lag in use if a candidate wins; True when the lag changed.

        Parameters
        ----------
        state : numpy.ndarray
            The search state (modified in place).
        qddot : numpy.ndarray
            (n,) the sample's acceleration of this step.
        torque_changes : numpy.ndarray
            (D_max + 1, n) ``τ_{j−d} − τ_{j−d−1}`` for d = 0 … D_max.
        """
        count = int(round(state[1]))
        previous = state[self._prev].copy()
        state[self._prev] = qddot
        state[1] = count + 1
        if count == 0:
            return False
        change = qddot - previous
        f = self._forget
        saa = state[self._saa]  # views: updated in place
        statistics = state[self._stt.start:self._sat.stop].reshape(2, self._d, self._n)
        saa *= f
        saa += change * change
        statistics *= f
        statistics[0] += torque_changes * torque_changes
        statistics[1] += torque_changes * change
        if count < self._min_count:
            return False
        scores = self.scores(state)
        best, current = int(scores.argmax()), self.lag(state)
        top = scores[best]
        scores[best] = -np.inf
        runner_up = scores.max()
        scores[best] = top
        switched = bool(best != current and scores[best] >= scores[current] + self._margin
                        and scores[best] >= runner_up + 0.5 * self._margin)
        if switched:
            state[0] = current = best
        state[2] = float(scores[current] >= scores[best] - 0.5 * self._margin)
        return switched
