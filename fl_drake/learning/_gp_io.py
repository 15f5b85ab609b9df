"""Private ``.npz`` serialisation of :class:`~fl_drake.learning.gaussian_process.OnlineGaussianProcess`."""

from __future__ import annotations

import json
from dataclasses import asdict
from os import PathLike
from typing import TYPE_CHECKING

import numpy as np

from fl_drake.learning._gp_types import GPConfig, SquaredExponentialKernel

if TYPE_CHECKING:
    from fl_drake.learning.gaussian_process import OnlineGaussianProcess

_BUFFERS = ("X_raw", "Y_raw", "Z", "zz", "Ys", "Kinv", "alpha")
_COUNTERS = ("n", "head", "offered", "since_refactor")


def _save_npz(gp: OnlineGaussianProcess, path: str | PathLike) -> None:
    """Write hyperparameters, config, scales, all ring buffers and counters (no pickle) to ``path``."""
    meta = {
        "kernel": {"lengthscales": list(gp.kernel.lengthscales), "signal_variance": gp.kernel.signal_variance},
        "config": asdict(gp.config),
        "input_dim": gp.input_dim,
        "output_dim": gp.output_dim,
    }
    meta.update({name: int(getattr(gp, "_" + name)) for name in _COUNTERS})
    buffers = {name: getattr(gp, "_" + name) for name in _BUFFERS}
    with open(path, "wb") as f:
        np.savez(
            f, meta=np.array(json.dumps(meta)), input_scale=gp.input_scale, output_scale=gp.output_scale, **buffers
        )


def _load_npz(cls: type[OnlineGaussianProcess], path: str | PathLike) -> OnlineGaussianProcess:
    """Inverse of :func:`_save_npz`; the result is bit-identical in predictions and future updates."""
    with np.load(path, allow_pickle=False) as data:
        meta = json.loads(str(data["meta"]))
        gp = cls(
            meta["input_dim"],
            meta["output_dim"],
            SquaredExponentialKernel(**meta["kernel"]),
            GPConfig(**meta["config"]),
            data["input_scale"],
            data["output_scale"],
        )
        for name in _BUFFERS:
            getattr(gp, "_" + name)[:] = data[name]
    for name in _COUNTERS:
        setattr(gp, "_" + name, int(meta[name]))
    gp._sync_derived()
    return gp
