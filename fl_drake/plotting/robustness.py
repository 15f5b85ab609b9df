"""Figures of robustness sweeps: DFKI-style success bars per condition, and per-condition curves.

Inputs are plain mappings (what the sweep summarisers return, or what a ``robustness.json`` file holds), so a figure
can be redrawn from the committed results without re-running anything.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ["plot_condition_curves", "plot_success_bars"]


def plot_success_bars(fractions: Mapping[str, Mapping[str, float]], path: str | Path, title: str = "") -> Path:
    """Success fraction per condition, one bar per variant side by side (the RealAIGym robustness figure).

    Parameters
    ----------
    fractions : Mapping[str, Mapping[str, float]]
        Variant → condition → success fraction in [0, 1]. Conditions are drawn in the order of the first variant;
        each variant's mean over its conditions goes into the legend.
    path : str or Path
        PNG file to write.
    title : str
        Figure title.

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib.pyplot as plt

    if not fractions:
        raise ValueError("fractions: expected at least one variant, received none")
    variants = list(fractions)
    conditions = list(next(iter(fractions.values())))
    width = 0.8 / len(variants)
    x = np.arange(len(conditions))
    fig, ax = plt.subplots(figsize=(max(6.0, 0.7 * len(conditions) + 2.0), 3.6))
    for i, variant in enumerate(variants):
        values = [float(fractions[variant].get(c, np.nan)) for c in conditions]
        mean = float(np.nanmean(values)) if values else float("nan")
        ax.bar(x + (i - (len(variants) - 1) / 2) * width, values, width, label=f"{variant} (mean {mean:.3f})")
    ax.set_xticks(x, conditions, rotation=35, ha="right")
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("success fraction")
    ax.grid(axis="y", alpha=0.3)
    ax.legend(fontsize=8, loc="lower left")
    if title:
        ax.set_title(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def plot_condition_curves(curves: Mapping[str, Mapping[str, tuple[Sequence[float], Sequence[float]]]],
                          path: str | Path, ylabel: str = "success", log_y: bool = False, title: str = "") -> Path:
    """One panel per condition: the outcome against the varied value, one line per variant.

    Parameters
    ----------
    curves : Mapping[str, Mapping[str, tuple[sequence, sequence]]]
        Condition → variant → (values of the condition, outcome per value) -- e.g. success 0/1 or an error ratio.
    path : str or Path
        PNG file to write.
    ylabel : str
        Label of the outcome axis.
    log_y : bool
        Logarithmic outcome axis (for error ratios).
    title : str
        Figure title.

    Returns
    -------
    Path
        ``path``.
    """
    import matplotlib.pyplot as plt

    if not curves:
        raise ValueError("curves: expected at least one condition, received none")
    names = list(curves)
    cols = min(4, len(names))
    rows = int(np.ceil(len(names) / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.4 * rows), squeeze=False)
    for ax, name in zip(axes.flat, names, strict=False):
        for variant, (xs, ys) in curves[name].items():
            ax.plot(np.asarray(xs, dtype=float), np.asarray(ys, dtype=float), marker="o", ms=3, label=variant)
        ax.set_title(name, fontsize=9)
        ax.set_ylabel(ylabel, fontsize=8)
        if log_y:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.tick_params(labelsize=7)
    for ax in list(axes.flat)[len(names):]:
        ax.set_visible(False)
    axes.flat[0].legend(fontsize=7)
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path
