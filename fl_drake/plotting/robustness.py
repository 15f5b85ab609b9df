"""Figures of robustness sweeps: DFKI-style success bars per condition, and per-condition curves.

Inputs are plain mappings (what the sweep summarisers return, or what a ``robustness.json`` file holds), so a figure
can be redrawn from the committed results without re-running anything.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ["plot_condition_curves", "plot_robustness_bars"]


def plot_robustness_bars(fractions: Mapping[str, Mapping[str, float]], path: str | Path,
                         title: str = "Pendubot robustness (DFKI v2 conditions)") -> Path:
    """DFKI-style bars: success fraction per condition, variants side by side, as PNG.

    Parameters
    ----------
    fractions : Mapping[str, Mapping[str, float]]
        Variant name → (condition → success fraction in [0, 1]), e.g. the ``"fractions"`` of
        :func:`fl_drake.experiments.pendubot_robustness.summarize_robustness` per variant.
    path : str or Path
        Output file (.png).
    title : str
        Figure title.

    Returns
    -------
    Path
        The written file.
    """
    import matplotlib.pyplot as plt

    if not fractions:
        raise ValueError("fractions: expected at least one variant, received none")
    conditions: list[str] = []
    for per in fractions.values():
        conditions += [c for c in per if c not in conditions]
    width = 0.8 / len(fractions)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.7 * len(conditions) * len(fractions) + 2.0), 4.0))
    x = np.arange(len(conditions))
    for j, (variant, per) in enumerate(fractions.items()):
        ax.bar(x + (j - (len(fractions) - 1) / 2) * width, [per.get(c, np.nan) for c in conditions], width,
               label=f"{variant} (mean {np.nanmean([per.get(c, np.nan) for c in conditions]):.2f})")
    ax.set_xticks(x, conditions, rotation=30, ha="right")
    ax.set_ylim(0.0, 1.05)
    ax.set_ylabel("success fraction")
    ax.set_title(title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path, dpi=110)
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
