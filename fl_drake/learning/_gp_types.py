"""Kernel and configuration value types of :mod:`fl_drake.learning.gaussian_process` (numpy only).

Import them from :mod:`fl_drake.learning` or :mod:`fl_drake.learning.gaussian_process`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from fl_drake._validation import choice, fail, integer, positive, real_tuple
from fl_drake.choices import Selection
from fl_drake.learning._kernel_math import as_matrix, sq_dist


@dataclass(frozen=True)
class SquaredExponentialKernel:
    """Squared-exponential (RBF, ARD) kernel ``k(x, x') = signal_variance * exp(-0.5 * sum(((x - x') / l)**2))``.

    Parameters
    ----------
    lengthscales : tuple[float, ...]
        ``(d,)`` lengthscales ``l`` in (input-scaled) input units; each finite and > 0 (any sequence or array is
        accepted and stored as a tuple of floats).
    signal_variance : float
        Prior variance of the latent function, in (scaled) output units squared; finite and > 0.
    """

    lengthscales: tuple[float, ...]
    signal_variance: float = 1.0

    def __post_init__(self) -> None:
        owner = "SquaredExponentialKernel"
        object.__setattr__(self, "lengthscales", real_tuple(owner, "lengthscales", self.lengthscales, low=0.0,
                                                            low_open=True))
        object.__setattr__(self, "signal_variance", positive(owner, "signal_variance", self.signal_variance))

    @property
    def input_dim(self) -> int:
        """Number ``d`` of input dimensions."""
        return len(self.lengthscales)

    def with_lengthscales(self, lengthscales: tuple[float, ...] | np.ndarray) -> SquaredExponentialKernel:
        """Return a copy with new lengthscales.

        Parameters
        ----------
        lengthscales : tuple[float, ...] or numpy.ndarray
            ``(d,)`` new lengthscales, scaled input units; finite and > 0.
        """
        return replace(self, lengthscales=lengthscales)

    def with_signal_variance(self, signal_variance: float) -> SquaredExponentialKernel:
        """Return a copy with a new signal variance.

        Parameters
        ----------
        signal_variance : float
            New prior variance, scaled output units squared; finite and > 0.
        """
        return replace(self, signal_variance=signal_variance)

    def evaluate(self, A: np.ndarray, B: np.ndarray) -> np.ndarray:
        """Kernel matrix between the rows of two input sets.

        Parameters
        ----------
        A : numpy.ndarray
            ``(nA, d)`` inputs, in the kernel's (scaled) input units.
        B : numpy.ndarray
            ``(nB, d)`` inputs, same units.

        Returns
        -------
        numpy.ndarray
            ``(nA, nB)`` kernel values, scaled output units squared.
        """
        ell = np.asarray(self.lengthscales)
        A = as_matrix(A, ell.size, "SquaredExponentialKernel.evaluate", "A") / ell
        B = as_matrix(B, ell.size, "SquaredExponentialKernel.evaluate", "B") / ell
        return self.signal_variance * np.exp(-0.5 * sq_dist(A, B))


@dataclass(frozen=True)
class GPConfig:
    """Dataset and numerics settings of :class:`OnlineGaussianProcess`.

    Parameters
    ----------
    capacity : int
        Maximum number of samples in the moving dataset (>= 1); the oldest leaves first.
    noise_variance : float
        Observation-noise variance in (scaled) output units squared (>= 0; ``noise_variance + jitter > 0``).
    selection : fl_drake.choices.Selection
        ``"fifo"`` (every kept sample enters) or ``"variance"`` (a kept sample enters only where the predictive
        standard deviation, scaled output units, exceeds ``variance_threshold``); a plain string is stored as the
        member.
    decimation : int
        Keep every ``decimation``-th offered sample (>= 1); applied before ``selection``.
    variance_threshold : float
        Threshold on the predictive std for ``selection="variance"`` (>= 0), scaled output units.
    refactor_every : int
        Number of dataset updates between full ``O(n^3)`` refactorisations (>= 1); bounds round-off drift. The
        sliding updates barely drift (measured, 200 points of a smooth 21-input stream, noise variance 1e-5 and
        1e-4: predictions within 2e-9 and 2e-10 of a refactored GP after 200, 1000 or 5000 slides alike), so the
        default 1000 amortises a refactorisation to about 1 us per update at n = 200 and 7 us at n = 500.
    jitter : float
        Extra diagonal added to the kernel matrix for numerical safety (>= 0), scaled output units squared.
    """

    capacity: int = 200
    noise_variance: float = 1e-4
    selection: Selection = Selection.FIFO
    decimation: int = 1
    variance_threshold: float = 0.0
    refactor_every: int = 1000
    jitter: float = 1e-8

    def __post_init__(self) -> None:
        owner = "GPConfig"
        for name in ("capacity", "decimation", "refactor_every"):
            object.__setattr__(self, name, integer(owner, name, getattr(self, name), 1))
        for name in ("noise_variance", "variance_threshold", "jitter"):
            object.__setattr__(self, name, positive(owner, name, getattr(self, name), allow_zero=True))
        if self.noise_variance + self.jitter <= 0.0:
            raise fail(owner, "jitter", f"> 0 when noise_variance = {self.noise_variance!r} "
                       "(noise_variance + jitter must be > 0)", self.jitter)
        object.__setattr__(self, "selection", choice(owner, "selection", self.selection, Selection))

    def to_dict(self) -> dict:
        """The fields as a JSON-ready dict (``selection`` as its string value); ``GPConfig(**d)`` inverts it."""
        return {
            "capacity": self.capacity,
            "noise_variance": self.noise_variance,
            "selection": self.selection.value,
            "decimation": self.decimation,
            "variance_threshold": self.variance_threshold,
            "refactor_every": self.refactor_every,
            "jitter": self.jitter,
        }
