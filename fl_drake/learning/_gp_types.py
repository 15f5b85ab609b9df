"""Kernel and configuration value types of :mod:`fl_drake.learning.gaussian_process` (numpy only).

Import them from :mod:`fl_drake.learning` or :mod:`fl_drake.learning.gaussian_process`.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, replace

import numpy as np

from fl_drake.learning._kernel_math import _as_matrix, _sq_dist

_SELECTIONS = ("fifo", "variance")


def _finite(value: object) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)


def _is_int(value: object) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


@dataclass(frozen=True)
class SquaredExponentialKernel:
    """Squared-exponential (RBF, ARD) kernel ``k(x, x') = signal_variance * exp(-0.5 * sum(((x - x') / l)**2))``.

    Parameters
    ----------
    lengthscales : tuple[float, ...]
        ``(d,)`` lengthscales ``l`` in (input-scaled) input units; each finite and > 0.
    signal_variance : float
        Prior variance of the latent function, in (scaled) output units squared; finite and > 0.
    """

    lengthscales: tuple[float, ...]
    signal_variance: float = 1.0

    def __post_init__(self) -> None:
        try:
            ls = tuple(float(v) for v in np.asarray(self.lengthscales, dtype=float).reshape(-1))
        except (TypeError, ValueError) as err:
            raise ValueError(f"lengthscales must be a sequence of floats, received {self.lengthscales!r}") from err
        if len(ls) == 0 or not all(math.isfinite(v) and v > 0.0 for v in ls):
            raise ValueError(f"lengthscales must be non-empty, finite and > 0, received {self.lengthscales!r}")
        object.__setattr__(self, "lengthscales", ls)
        if not _finite(self.signal_variance) or self.signal_variance <= 0.0:
            raise ValueError(f"signal_variance must be finite and > 0, received {self.signal_variance!r}")
        object.__setattr__(self, "signal_variance", float(self.signal_variance))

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
        return replace(self, lengthscales=tuple(np.asarray(lengthscales, dtype=float).reshape(-1)))

    def with_signal_variance(self, signal_variance: float) -> SquaredExponentialKernel:
        """Return a copy with a new signal variance.

        Parameters
        ----------
        signal_variance : float
            New prior variance, scaled output units squared; finite and > 0.
        """
        return replace(self, signal_variance=float(signal_variance))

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
        A = _as_matrix(A, ell.size, "A") / ell
        B = _as_matrix(B, ell.size, "B") / ell
        return self.signal_variance * np.exp(-0.5 * _sq_dist(A, B))


@dataclass(frozen=True)
class GPConfig:
    """Dataset and numerics settings of :class:`OnlineGaussianProcess`.

    Parameters
    ----------
    capacity : int
        Maximum number of samples in the moving dataset (>= 1); the oldest leaves first.
    noise_variance : float
        Observation-noise variance in (scaled) output units squared (>= 0; ``noise_variance + jitter > 0``).
    selection : str
        ``"fifo"`` (every kept sample enters) or ``"variance"`` (a kept sample enters only where the predictive
        standard deviation, scaled output units, exceeds ``variance_threshold``).
    decimation : int
        Keep every ``decimation``-th offered sample (>= 1); applied before ``selection``.
    variance_threshold : float
        Threshold on the predictive std for ``selection="variance"`` (>= 0).
    refactor_every : int
        Number of dataset updates between full refactorisations (>= 1).
    jitter : float
        Extra diagonal added to the kernel matrix for numerical safety (>= 0).
    """

    capacity: int = 200
    noise_variance: float = 1e-4
    selection: str = "fifo"
    decimation: int = 1
    variance_threshold: float = 0.0
    refactor_every: int = 200
    jitter: float = 1e-8

    def __post_init__(self) -> None:
        for name in ("capacity", "decimation", "refactor_every"):
            value = getattr(self, name)
            if not _is_int(value) or value < 1:
                raise ValueError(f"{name} must be an integer >= 1, received {value!r}")
            object.__setattr__(self, name, int(value))
        for name in ("noise_variance", "variance_threshold", "jitter"):
            value = getattr(self, name)
            if not _finite(value) or value < 0.0:
                raise ValueError(f"{name} must be a finite float >= 0, received {value!r}")
            object.__setattr__(self, name, float(value))
        if self.noise_variance + self.jitter <= 0.0:
            raise ValueError(f"noise_variance + jitter must be > 0, received {self.noise_variance!r} + {self.jitter!r}")
        if self.selection not in _SELECTIONS:
            raise ValueError(f"selection must be one of {_SELECTIONS}, received {self.selection!r}")
