"""Validation of the plain-data state of :class:`~fl_drake.learning.OnlineGaussianProcess` (private module).

:func:`parse_state` checks a ``{"meta": ..., "arrays": ...}`` dict (the output of ``OnlineGaussianProcess.to_state``,
possibly read back from a file) and returns its typed pieces; every problem is a ``ValueError`` naming the entry,
in the form ``"{owner}.state['arrays']['kinv_base']: expected ..., received ..."``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from fl_drake._validation import fail, instance, integer
from fl_drake.learning._gp_types import GPConfig, SquaredExponentialKernel
from fl_drake.learning._kernel_math import array_error, as_matrix, as_vector, positive_scale
from fl_drake.learning._sliding_inverse import SlidingWindowInverse

ARRAY_NAMES = ("X", "Y", "sq_norms", "kinv_base", "kinv_pairs", "alpha", "input_scale", "output_scale")
META_NAMES = ("input_dim", "output_dim", "kernel", "config", "n_samples", "head", "offered", "since_refactor")


@dataclass(frozen=True)
class ParsedState:
    """Checked pieces of a GP state (see ``OnlineGaussianProcess.to_state`` for the meaning of each).

    Attributes
    ----------
    input_dim, output_dim : int
        ``d`` and ``p``.
    kernel : SquaredExponentialKernel
        The kernel.
    config : GPConfig
        The configuration.
    input_scale, output_scale : numpy.ndarray
        ``(d,)`` and ``(p,)`` positive scales.
    X, Y, Z, sq_norms, kinv_base, kinv_pairs, alpha : numpy.ndarray
        Slot-ordered dataset ``(n, d)``, ``(n, p)``, scaled inputs ``X / (input_scale * lengthscales)`` ``(n, d)``
        and their squared norms ``(n,)``; inverse ``(n, n)`` base and ``(n, 2 r)`` deferred
        pairs; ``(n, p)`` weights.
    head, offered, since_refactor : int
        Counters.
    """

    input_dim: int
    output_dim: int
    kernel: SquaredExponentialKernel
    config: GPConfig
    input_scale: np.ndarray
    output_scale: np.ndarray
    X: np.ndarray
    Y: np.ndarray
    Z: np.ndarray
    sq_norms: np.ndarray
    kinv_base: np.ndarray
    kinv_pairs: np.ndarray
    alpha: np.ndarray
    head: int
    offered: int
    since_refactor: int


def _mapping(owner: str, name: str, value: object, keys: tuple[str, ...]) -> Mapping:
    instance(owner, name, value, Mapping)
    missing = [key for key in keys if key not in value]
    if missing:
        raise array_error(owner, name, f"a mapping with the keys {list(keys)}", f"a mapping without {missing}")
    return value


def parse_state(state: object, owner: str) -> ParsedState:
    """Check ``state`` (see the module docstring) and return its pieces; ``ValueError`` on the first problem."""
    state = _mapping(owner, "state", state, ("meta", "arrays"))
    meta = _mapping(owner, "state['meta']", state["meta"], META_NAMES)
    arrays = _mapping(owner, "state['arrays']", state["arrays"], ARRAY_NAMES)
    m = "state['meta']"
    d = integer(owner, f"{m}['input_dim']", meta["input_dim"], 1)
    p = integer(owner, f"{m}['output_dim']", meta["output_dim"], 1)
    kernel_meta = _mapping(owner, f"{m}['kernel']", meta["kernel"], ("lengthscales", "signal_variance"))
    kernel = SquaredExponentialKernel(kernel_meta["lengthscales"], kernel_meta["signal_variance"])
    if kernel.input_dim != d:
        raise fail(owner, f"{m}['kernel']['lengthscales']", f"{d} values (input_dim)", kernel.lengthscales)
    config_meta = instance(owner, f"{m}['config']", meta["config"], Mapping)
    try:
        config = GPConfig(**config_meta)
    except TypeError as err:  # unknown or missing field names
        raise fail(owner, f"{m}['config']", f"the fields of GPConfig ({err})", dict(config_meta)) from None
    cap = config.capacity
    n = integer(owner, f"{m}['n_samples']", meta["n_samples"], 0, cap)
    head = integer(owner, f"{m}['head']", meta["head"], 0, cap - 1 if n == cap else 0)
    offered = integer(owner, f"{m}['offered']", meta["offered"], 0)
    since = integer(owner, f"{m}['since_refactor']", meta["since_refactor"], 0, config.refactor_every - 1)
    a = "state['arrays']"
    X = as_matrix(arrays["X"], d, owner, f"{a}['X']", rows=n)
    Y = as_matrix(arrays["Y"], p, owner, f"{a}['Y']", rows=n)
    sq_norms = as_vector(arrays["sq_norms"], n, owner, f"{a}['sq_norms']")
    base = as_matrix(arrays["kinv_base"], n, owner, f"{a}['kinv_base']", rows=n)
    if not np.array_equal(base, base.T):
        raise array_error(owner, f"{a}['kinv_base']", "a symmetric matrix", "a non-symmetric one")
    try:
        shape = np.shape(arrays["kinv_pairs"])
    except ValueError:  # ragged nested sequences
        shape = None
    cols = shape[1] if shape is not None and len(shape) == 2 else -1
    if cols < 0 or cols % 2 or (cols and n < cap):
        expected = f"shape ({n}, 2 r)" + (" with r = 0 (window not full)" if n < cap else "")
        raise array_error(owner, f"{a}['kinv_pairs']", f"a finite array of {expected}", f"shape {shape}")
    pairs = as_matrix(arrays["kinv_pairs"], cols, owner, f"{a}['kinv_pairs']", rows=n)
    alpha = as_matrix(arrays["alpha"], p, owner, f"{a}['alpha']", rows=n)
    input_scale = positive_scale(arrays["input_scale"], d, owner, f"{a}['input_scale']")
    output_scale = positive_scale(arrays["output_scale"], p, owner, f"{a}['output_scale']")
    Z = X * (1.0 / (input_scale * np.asarray(kernel.lengthscales)))  # as OnlineGaussianProcess.add scales x
    if not np.allclose(sq_norms, np.einsum("ij,ij->i", Z, Z), rtol=1e-9, atol=1e-300):
        raise array_error(owner, f"{a}['sq_norms']", "the squared norms of X / (input_scale * lengthscales)",
                          "other values")
    return ParsedState(d, p, kernel, config, input_scale, output_scale, X, Y, Z, sq_norms, base, pairs, alpha, head,
                       offered, since)


def build_state(
    input_dim: int,
    output_dim: int,
    kernel: SquaredExponentialKernel,
    config: GPConfig,
    input_scale: np.ndarray,
    output_scale: np.ndarray,
    offered: int,
    core: SlidingWindowInverse,
) -> dict:
    """The ``{"meta": ..., "arrays": ...}`` state of a GP (see ``OnlineGaussianProcess.to_state``); copies."""
    n = core.n
    meta = {
        "input_dim": input_dim,
        "output_dim": output_dim,
        "kernel": {"lengthscales": list(kernel.lengthscales), "signal_variance": kernel.signal_variance},
        "config": config.to_dict(),
        "n_samples": n,
        "head": core.head,
        "offered": offered,
        "since_refactor": core.since_refactor,
    }
    arrays = {
        "X": core.X[:n].copy(),
        "Y": core.Y[:n].copy(),
        "sq_norms": core.zz[:n].copy(),
        "kinv_base": core.base_matrix(),
        "kinv_pairs": core.pending_pairs(),
        "alpha": core.alpha[:n].copy(),
        "input_scale": input_scale.copy(),
        "output_scale": output_scale.copy(),
    }
    return {"meta": meta, "arrays": arrays}
