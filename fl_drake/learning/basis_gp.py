"""A Gaussian process with explicit basis functions: f(x) = h(x)ᵀβ + g(x), g ~ GP(0, k) (Rasmussen & Williams §2.7).

Where the squared-exponential GP reverts to zero away from its data, the basis part keeps the form a physical model
implies: for ε_u of a Pendubot, the passive row's rigid-body features (:mod:`fl_drake.learning._bases`), in which
ε_u is exactly linear whatever the parameter error. The weights β are fitted once, by ridge least squares on the
batch the GP is built from (:func:`basis_weights`), and then fixed; the GP part g holds what the basis
does not explain, y − h(x)ᵀβ, and takes later samples as any :class:`~fl_drake.learning.OnlineGaussianProcess`.
With the weights fitted by generalised least squares under the GP's own covariance the mean would be R&W's
eq. 2.41 exactly; ordinary least squares is the two-stage approximation (the GP's data are dense, the features
few). The latent variance (``predict(return_std=True)``, ``variance_ratio_with_gradient``) is the GP part's: it
says where g has data, not how well β is known.
"""

from __future__ import annotations

import numpy as np

from fl_drake._validation import fail
from fl_drake.learning._bases import BASES, basis_features
from fl_drake.learning._gp_types import GPConfig, SquaredExponentialKernel
from fl_drake.learning._kernel_math import as_matrix, as_points, as_vector
from fl_drake.learning.gaussian_process import OnlineGaussianProcess

__all__ = ["BasisGaussianProcess", "basis_features", "basis_weights"]

_OWNER = "BasisGaussianProcess"


class BasisGaussianProcess(OnlineGaussianProcess):
    """:class:`~fl_drake.learning.OnlineGaussianProcess` plus a fixed linear part h(x)ᵀβ in named features.

    Every method of the base class works in original units (targets y, predictions h(x)ᵀβ + g(x)); the dataset the
    window holds (``X``, ``Y``) is the GP part's: ``Y`` = y − h(x)ᵀβ.

    Parameters
    ----------
    input_dim, output_dim, kernel, config, input_scale, output_scale
        As for :class:`~fl_drake.learning.OnlineGaussianProcess` (the GP part).
    basis : str
        Name of the features h (a key of :data:`fl_drake.learning._bases.BASES`, e.g. ``"pendubot_passive"``);
        its input dimension must be ``input_dim``.
    weights : numpy.ndarray
        β, ``(k, output_dim)`` for the basis' ``k`` features, in output units per feature unit; finite.
    """

    def __init__(self, input_dim: int, output_dim: int, kernel: SquaredExponentialKernel,
                 config: GPConfig | None = None, input_scale: np.ndarray | None = None,
                 output_scale: np.ndarray | None = None, *, basis: str, weights: np.ndarray) -> None:
        super().__init__(input_dim, output_dim, kernel, config, input_scale, output_scale)
        if basis not in BASES:
            raise fail(_OWNER, "basis", f"one of {sorted(BASES)}", basis)
        dim, k, _ = BASES[basis]
        if dim != self.input_dim:
            raise fail(_OWNER, "basis", f"a basis of input dimension {self.input_dim}",
                       f"{basis!r} (input dimension {dim})")
        self._basis = basis
        self._beta = as_matrix(weights, self.output_dim, _OWNER, "weights", rows=k).copy()

    # ------------------------------------------------------------------ the basis part
    def _linear(self, X: np.ndarray) -> np.ndarray:
        """h(X)ᵀβ, (m, p), at (m, d) queries."""
        return basis_features(self._basis, X)[0] @ self._beta

    def basis_mean(self, X: np.ndarray) -> np.ndarray:
        """h(x)ᵀβ alone (the part outside the GP's window).

        Parameters
        ----------
        X : numpy.ndarray
            ``(d,)`` or ``(m, d)`` inputs, original units; finite.

        Returns
        -------
        numpy.ndarray
            ``(p,)`` or ``(m, p)``, output units.
        """
        Xq, single = as_points(X, self.input_dim, f"{_OWNER}.basis_mean", "X")
        out = self._linear(Xq)
        return out[0] if single else out

    # ------------------------------------------------------------------ dataset: the GP part takes y − h(x)ᵀβ
    # (add_batch is the base class's: it offers each row through add)
    def add(self, x: np.ndarray, y: np.ndarray, *, validate: bool = True) -> bool:  # noqa: D102 (inherited)
        if validate:
            x = as_vector(x, self.input_dim, f"{_OWNER}.add", "x")
            y = as_vector(y, self.output_dim, f"{_OWNER}.add", "y")
        return super().add(x, y - self._linear(x[None, :])[0], validate=False)

    def add_and_predict(self, x: np.ndarray, y: np.ndarray, query: np.ndarray, *,  # noqa: D102 (inherited)
                        validate: bool = True) -> np.ndarray:
        self.add(x, y, validate=validate)
        return self.predict(query, validate=validate)

    def fit_hyperparameters(self, X: np.ndarray, Y: np.ndarray, **bounds) -> object:  # noqa: D102 (inherited)
        X = as_matrix(X, self.input_dim, f"{_OWNER}.fit_hyperparameters", "X")
        Y = as_matrix(Y, self.output_dim, f"{_OWNER}.fit_hyperparameters", "Y", rows=X.shape[0])
        return super().fit_hyperparameters(X, Y - self._linear(X), **bounds)

    # ------------------------------------------------------------------ predictions: h(x)ᵀβ + g(x)
    def predict(self, X: np.ndarray, return_std: bool = False, *,  # noqa: D102 (inherited)
                validate: bool = True) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
        out = super().predict(X, return_std, validate=validate)
        Xq = np.atleast_2d(np.asarray(X, dtype=float))
        lin = self._linear(Xq)
        lin = lin[0] if np.ndim(X) == 1 else lin
        return (out[0] + lin, out[1]) if return_std else out + lin

    def _mean_and_gradient(self, Xq: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        mean, grad = super()._mean_and_gradient(Xq)
        H, J = basis_features(self._basis, Xq)
        return mean + H @ self._beta, grad + np.einsum("kp,mkd->mpd", self._beta, J)

    # ------------------------------------------------------------------ state
    def to_state(self) -> dict:
        """As :meth:`OnlineGaussianProcess.to_state`, plus ``meta["basis"]`` (name) and ``arrays["basis_weights"]``."""
        state = super().to_state()
        state["meta"]["basis"] = self._basis
        state["arrays"]["basis_weights"] = self._beta.copy()
        return state

    @classmethod
    def from_state(cls, state: dict) -> BasisGaussianProcess:
        """Rebuild from :meth:`to_state` output (``ValueError`` naming a wrong entry); bit-identical predictions.

        Parameters
        ----------
        state : dict
            ``{"meta": ..., "arrays": ...}`` with the basis entries.
        """
        owner = f"{_OWNER}.from_state"
        try:
            meta, arrays = dict(state["meta"]), dict(state["arrays"])
            basis, weights = meta.pop("basis"), arrays.pop("basis_weights")
        except (KeyError, TypeError):
            raise fail(owner, "state", "a state with meta['basis'] and arrays['basis_weights']",
                       type(state).__name__) from None
        plain = OnlineGaussianProcess.from_state({"meta": meta, "arrays": arrays})
        gp = cls(plain.input_dim, plain.output_dim, plain.kernel, plain.config, plain.input_scale,
                 plain.output_scale, basis=basis, weights=weights)
        gp.__dict__.update({k: val for k, val in plain.__dict__.items() if k not in ("_basis", "_beta")})
        return gp

    @property
    def basis(self) -> str:
        """Name of the features h."""
        return self._basis

    @property
    def weights(self) -> np.ndarray:
        """β, ``(k, p)`` (a copy)."""
        return self._beta.copy()


def basis_weights(basis: str, X: np.ndarray, Y: np.ndarray, *, ridge: float = 1e-8) -> np.ndarray:
    """β of ``Y ≈ h(X)ᵀβ`` by ridge least squares, for :class:`BasisGaussianProcess` ``(weights=)``.

    Parameters
    ----------
    basis : str
        Name of the features (a key of :data:`fl_drake.learning._bases.BASES`).
    X : numpy.ndarray
        ``(m, d)`` inputs, original units; finite.
    Y : numpy.ndarray
        ``(m, p)`` targets, original units; finite.
    ridge : float
        Ridge weight relative to each feature column's mean square (dimensionless, >= 0).

    Returns
    -------
    numpy.ndarray
        β ``(k, p)``.
    """
    owner = "basis_weights"
    if basis not in BASES:
        raise fail(owner, "basis", f"one of {sorted(BASES)}", basis)
    X = as_matrix(X, BASES[basis][0], owner, "X")
    p = np.shape(Y)[1] if np.ndim(Y) == 2 else 0
    Y = as_matrix(Y, max(p, 1), owner, "Y", rows=X.shape[0])
    if isinstance(ridge, bool) or not (isinstance(ridge, (int, float)) and np.isfinite(ridge) and ridge >= 0.0):
        raise fail(owner, "ridge", "a finite number >= 0", ridge)
    H = basis_features(basis, X)[0]
    scale = np.sqrt(np.mean(H * H, axis=0)) + 1e-12  # columns to unit RMS, so the ridge is scale-free
    Hs = H / scale
    A = Hs.T @ Hs + ridge * X.shape[0] * np.eye(H.shape[1])
    return np.linalg.solve(A, Hs.T @ Y) / scale[:, None]
