"""Figures of the iiwa tracking experiment, drawn from :class:`~fl_drake.experiments.iiwa_tracking.TrackingResult`.

No simulation happens here. Every function writes a PNG and returns its path; figures are closed after saving, and
the backend is left to the user (the CLI selects Agg).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from fl_drake.experiments.iiwa_results import TrackingResult

__all__ = ["plot_fig2_analogue", "plot_payload_change", "plot_rms_bars"]

_COLORS = {"nominal": "tab:red", "learned": "tab:blue", "oracle": "tab:green", "pd": "tab:gray",
           "adaptive": "tab:purple", "drake_idc": "tab:orange", "learned_measured": "tab:cyan"}


def _check(result: object, name: str) -> TrackingResult:
    if not isinstance(result, TrackingResult):
        raise ValueError(f"{name}: expected a TrackingResult, received {type(result).__name__}")
    return result


def _runs(results: Mapping[str, TrackingResult]) -> dict[str, TrackingResult]:
    if not results:
        raise ValueError("results: expected at least one TrackingResult, received none")
    return {name: _check(r, f"results[{name!r}]") for name, r in results.items()}


def _output(path: str | Path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    return path


def _save(fig: plt.Figure, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_fig2_analogue(
    nominal: TrackingResult,
    learned: TrackingResult,
    path: str | Path,
    joints: Sequence[int] = (1, 2, 4),
) -> Path:
    """The paper's Fig. 2: ``|e|`` of three joints and the end-effector path, nominal (red) vs learned (blue).

    Parameters
    ----------
    nominal, learned : TrackingResult
        Runs of the nominal and the learned controller on the same task.
    path : str or Path
        Output PNG file (parent directories are created).
    joints : sequence of int
        Three 1-based joint numbers to show (default 1, 2 and 4, as in the paper).

    Returns
    -------
    Path
        The written file.
    """
    nominal, learned = _check(nominal, "nominal"), _check(learned, "learned")
    joints = tuple(joints)
    n = nominal.q.shape[1]
    if len(joints) != 3 or any(not isinstance(j, int) or not 1 <= j <= n for j in joints):
        raise ValueError(f"joints: expected three joint numbers in [1, {n}], received {joints!r}")
    path = _output(path)
    fig = plt.figure(figsize=(11, 8))
    for i, joint in enumerate(joints):
        ax = fig.add_subplot(2, 2, i + 1)
        for label, result in (("nominal", nominal), ("learned", learned)):
            ax.semilogy(result.t, np.maximum(np.abs(result.error[:, joint - 1]), 1e-9), color=_COLORS[label],
                        lw=0.8, label=label)
        ax.set_title(f"joint {joint}")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("|q - q_d| [rad]")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(loc="upper right")
    ax = fig.add_subplot(2, 2, 4, projection="3d")
    ax.plot(*nominal.ee_desired.T, color="k", lw=1.0, ls="--", label="desired")
    ax.plot(*nominal.ee_actual.T, color=_COLORS["nominal"], lw=0.8, label="nominal")
    ax.plot(*learned.ee_actual.T, color=_COLORS["learned"], lw=0.8, label="learned")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.set_title("end-effector path")
    ax.legend(loc="upper left")
    cfg = learned.config
    bits = cfg.sensing.encoder_bits
    fig.suptitle(f"iiwa 7, {100 * cfg.mismatch:.0f} % mismatch, encoder "
                 f"{'ideal' if bits is None else f'{bits} bit'}{', friction' if cfg.friction else ''}")
    return _save(fig, path)


def plot_rms_bars(results: Mapping[str, TrackingResult], path: str | Path, final_period: bool = True) -> Path:
    """Per-joint RMS tracking error bars (log scale) for several controllers.

    Parameters
    ----------
    results : Mapping[str, TrackingResult]
        Runs by controller name (e.g. nominal, learned, oracle), drawn in this order.
    path : str or Path
        Output PNG file (parent directories are created).
    final_period : bool
        Use ``final_period_rms_error`` (default) instead of the whole-run ``rms_error``.

    Returns
    -------
    Path
        The written file.
    """
    runs = _runs(results)
    path = _output(path)
    n = next(iter(runs.values())).q.shape[1]
    width = 0.8 / len(runs)
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for i, (name, result) in enumerate(runs.items()):
        values = result.final_period_rms_error if final_period else result.rms_error
        ax.bar(np.arange(1, n + 1) + (i - (len(runs) - 1) / 2) * width, np.maximum(values, 1e-9), width,
               label=name, color=_COLORS.get(name))
    ax.set_yscale("log")
    ax.set_xticks(np.arange(1, n + 1))
    ax.set_xlabel("joint")
    ax.set_ylabel(("final-period " if final_period else "") + "RMS error [rad]")
    ax.grid(True, axis="y", which="both", alpha=0.3)
    ax.legend()
    return _save(fig, path)


def plot_payload_change(results: Mapping[str, TrackingResult], path: str | Path, before_s: float = 2.0,
                        after_s: float = 6.0) -> Path:
    """Error norm ``‖q − q_d‖`` around the payload change, one curve per controller (log scale).

    Parameters
    ----------
    results : Mapping[str, TrackingResult]
        Runs with the same payload (by label).
    path : str or Path
        Output PNG file (parent directories are created).
    before_s, after_s : float
        Window shown before and after the change [s], > 0.

    Returns
    -------
    Path
        The written file.
    """
    runs = _runs(results)
    payloads = {r.config.payload.attach_at_s for r in runs.values() if r.config.payload is not None}
    if len(payloads) != 1 or any(r.config.payload is None for r in runs.values()):
        raise ValueError("results: expected runs that share one payload change, received "
                         f"attach times {sorted(payloads)}")
    change = payloads.pop()
    path = _output(path)
    fig, ax = plt.subplots(figsize=(10, 4.5))
    for name, result in runs.items():
        window = (result.t >= change - before_s) & (result.t <= change + after_s)
        norm = np.linalg.norm(result.error[window], axis=1)
        label = name if result.recovery_time_s is None else f"{name} (recovery {result.recovery_time_s:.2f} s)"
        ax.semilogy(result.t[window] - change, np.maximum(norm, 1e-9), lw=0.8, label=label,
                    color=_COLORS.get(name))
    ax.axvline(0.0, color="k", lw=0.8, ls="--")
    ax.set_xlabel("t − t_attach [s]")
    ax.set_ylabel("‖q − q_d‖ [rad]")
    mass = next(iter(runs.values())).config.payload.mass_kg
    ax.set_title(f"iiwa 7: a {mass:g}-kg payload attached at t = {change:g} s (unknown to the controllers)")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    return _save(fig, path)
