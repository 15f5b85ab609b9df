"""Seeded white Gaussian noise, one sample per control period, reproducible from (seed, stream, step).

:class:`GaussianNoiseSource` outputs ``σ ⊙ z_k`` during step ``k = floor(t / Tc)``, with ``z_k ~ N(0, I)`` drawn
from a counter-based Philox generator keyed by ``(seed, stream + 1)`` whose counter's second 64-bit word is ``k``.
The output is a pure function of the context time: no state, identical whenever it is evaluated within a step
(before or after the plant's update at ``t_k``) and identical on a replay, with no dependence on how often or in
which order it is evaluated.

Why the counter's *second* word: Philox advances its counter by one per 4 × 64 bits it produces, so counters k and
k + 1 in the *first* word give overlapping streams as soon as more than four normals are drawn per step (measured:
element 4 of step k equals element 0 of step k + 1). Putting k in the second word leaves 2**64 blocks to each step.
Stream ``s`` uses key word ``s + 1``: key ``(seed, 0)`` is that of an integer seed alone, used elsewhere
(:class:`~fl_drake.world.JointEncoder`).

Cost: constructing a Philox generator takes about 12 µs; the source keeps one and *resets its whole state* to
``(key, counter)`` before each draw (about 5 µs per sample), so the draw does not depend on any previous call.
"""

from __future__ import annotations

import numpy as np
from pydrake.systems.framework import BasicVector, Context, LeafSystem

from fl_drake import _sampling as step_records
from fl_drake import _validation as v

__all__ = ["GaussianNoiseSource"]


class GaussianNoiseSource(LeafSystem):
    """White Gaussian noise held over each control period.

    Ports
    -----
    output ``noise`` : (size,)
        ``σ ⊙ z_k`` during step ``k = floor(t / Tc)`` (t < 0 counts as step 0); elements with σ = 0 are exactly 0.

    Parameters
    ----------
    std : float or sequence of float
        σ per element, each finite and >= 0; a scalar needs ``size``.
    period_s : float
        Tc [s], > 0.
    seed : int
        Seed in [0, 2**64).
    stream : int
        Index of the noise stream in [0, 2**64 − 1): sources with the same seed and different streams are
        independent.
    size : int, optional
        Output size for a scalar ``std`` (>= 1).
    """

    def __init__(self, std: float | tuple[float, ...], period_s: float, seed: int = 0, stream: int = 0,
                 size: int | None = None):
        super().__init__()
        owner = type(self).__name__
        if size is not None:
            size = v.integer(owner, "size", size, 1)
        if v.is_real(std):
            if size is None:
                raise ValueError(f"{owner}: size: expected an int >= 1 with a scalar std, received None")
            std = (std,) * size
        sigma = np.asarray(v.real_tuple(owner, "std", std, size=size, low=0.0))
        self._std = sigma
        self._period = v.positive(owner, "period_s", period_s, unit="s")
        self._seed = v.integer(owner, "seed", seed, 0, 2**64 - 1)
        self._stream = v.integer(owner, "stream", stream, 0, 2**64 - 2)
        # Scratch generator: its state is overwritten from (key, counter) before every draw (see the module docs).
        self._bits = np.random.Philox(key=self._seed + ((self._stream + 1) << 64), counter=0)
        self._rng = np.random.Generator(self._bits)
        self._fresh_state = self._bits.state
        self._noise_port = self.DeclareVectorOutputPort("noise", sigma.size, self._calc_noise,
                                                        prerequisites_of_calc={self.time_ticket()})

    @property
    def std(self) -> np.ndarray:
        """σ per element, ``(size,)``."""
        return self._std.copy()

    @property
    def period_s(self) -> float:
        """Tc [s]."""
        return self._period

    def get_noise_output_port(self):
        """Output port ``noise`` (size)."""
        return self._noise_port

    def step_index(self, time: float) -> int:
        """``k = floor(t / Tc)``, robust to rounding at ``t_k`` (negative times give 0).

        Parameters
        ----------
        time : float
            Time [s].
        """
        return max(step_records.step_index(time, self._period), 0)

    def sample(self, step: int) -> np.ndarray:
        """The noise of step ``step``: ``σ ⊙ z_step``, ``(size,)``.

        Parameters
        ----------
        step : int
            Step index k >= 0.
        """
        step = v.integer(type(self).__name__ + ".sample", "step", step, 0, 2**64 - 1)
        fresh = self._fresh_state
        self._bits.state = {**fresh, "state": {"counter": np.array([0, step, 0, 0], dtype=np.uint64),
                                               "key": fresh["state"]["key"]}}
        return self._std * self._rng.standard_normal(self._std.size)

    def _calc_noise(self, context: Context, output: BasicVector) -> None:
        output.SetFromVector(self.sample(self.step_index(context.get_time())))
