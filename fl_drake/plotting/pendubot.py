"""Figures of the Pendubot swing-up from a :class:`~fl_drake.experiments.pendubot_swingup.SwingUpResult`.

* :func:`plot_swingup_iterations` -- Fig. 4 analogue: reference (dashed) vs actual (solid) joint angles of every
  iteration, and the actuated-joint error of iteration 1 with and without ε_a.
* :func:`plot_swingup_frames` -- Fig. 5 analogue: stroboscopic frames of the last (successful) trial.
* :func:`plot_swingup_scores` -- the v2 leaderboard score of each executed trial and the planner time;

Figures only, from results: no simulation, no diagram (the Meshcat replay is
:func:`fl_drake.diagrams.swingup_replay.write_swingup_html`).
"""

from __future__ import annotations

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from fl_drake.controller.trajectory_stabilizer import wrap_angle
from fl_drake.experiments.pendubot_results import IterationResult, SwingUpResult

__all__ = [
    "plot_swingup_frames",
    "plot_swingup_iterations",
    "plot_swingup_scores",
]


def _check(result: SwingUpResult) -> list[IterationResult]:
    if not isinstance(result, SwingUpResult):
        raise ValueError(f"result: expected SwingUpResult, received {type(result).__name__}")
    trials = [it for it in result.iterations if it.times.size]
    if not trials:
        raise ValueError("result: expected at least one executed trial, received none (every plan failed)")
    return trials


def plot_swingup_iterations(result: SwingUpResult, path: str | Path) -> Path:
    """Fig. 4 analogue, written as PNG.

    Parameters
    ----------
    result : SwingUpResult
        Output of :func:`run_pendubot_swingup` (with ``compare_without_residual`` for the error panel).
    path : str or Path
        Output file (.png).

    Returns
    -------
    Path
        The written file.
    """
    trials = _check(result)
    path = Path(path)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    colors = plt.cm.viridis(np.linspace(0.0, 0.85, len(trials)))
    first = trials[0]
    T1 = first.plan.duration
    mask = first.times <= T1
    axes[0].plot(first.times[mask], np.abs(wrap_angle(first.actual[mask, 0] - first.record.reference[mask, 0])),
                 color="tab:blue", label="with ε_a")
    if result.without_residual is not None and result.without_residual.times.size:
        other = result.without_residual
        m2 = other.times <= T1
        axes[0].plot(other.times[m2], np.abs(wrap_angle(other.actual[m2, 0] - other.record.reference[m2, 0])),
                     color="tab:red", label="without ε_a (PFL + feedback only)")
    axes[0].set_yscale("log")
    axes[0].set_title("iteration 1: |q_a − q_a,d|")
    axes[0].set_xlabel("t [s]")
    axes[0].set_ylabel("[rad]")
    axes[0].legend(fontsize=8)
    for joint, ax in zip((0, 1), axes[1:], strict=True):
        for color, it in zip(colors, trials, strict=True):
            ax.plot(it.times, it.record.reference[:, joint], "--", color=color, lw=1.2)
            ax.plot(it.times, it.actual[:, joint], "-", color=color, lw=1.2,
                    label=f"iteration {it.iteration}" + (" ✓" if it.success else ""))
        ax.set_title(f"{'q_a (shoulder)' if joint == 0 else 'q_u (elbow)'}: reference dashed, actual solid")
        ax.set_xlabel("t [s]")
        ax.set_ylabel("[rad]")
        ax.set_ylim(-2 * np.pi, 2 * np.pi)
    axes[1].legend(fontsize=8)
    fig.suptitle(f"Pendubot swing-up, mismatch {result.config.mismatch:.0%} (seed {result.config.seed})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_swingup_frames(result: SwingUpResult, path: str | Path, num_frames: int = 14) -> Path:
    """Fig. 5 analogue: stroboscopic frames of the last executed trial, as PNG.

    Parameters
    ----------
    result : SwingUpResult
        Output of :func:`run_pendubot_swingup`.
    path : str or Path
        Output file (.png).
    num_frames : int
        Frames drawn between t = 0 and the plan's end (>= 2).

    Returns
    -------
    Path
        The written file.
    """
    trials = _check(result)
    if not isinstance(num_frames, int) or num_frames < 2:
        raise ValueError(f"num_frames: expected an int >= 2, received {num_frames!r}")
    it = trials[-1]
    p = result.true_parameters
    path = Path(path)
    end = min(it.plan.duration + 0.5, float(it.times[-1]))
    instants = np.linspace(0.0, end, num_frames)
    fig, ax = plt.subplots(figsize=(6, 6))
    for j, t in enumerate(instants):
        q = it.actual[min(int(np.searchsorted(it.times, t - 1e-9)), it.times.size - 1), :2]
        elbow = np.array([p.l1 * np.sin(q[0]), -p.l1 * np.cos(q[0])])
        tip = elbow + np.array([p.l2 * np.sin(q[0] + q[1]), -p.l2 * np.cos(q[0] + q[1])])
        alpha = 0.15 + 0.85 * j / (num_frames - 1)
        ax.plot([0, elbow[0]], [0, elbow[1]], "-", color="tab:orange", lw=4, alpha=alpha)
        ax.plot([elbow[0], tip[0]], [elbow[1], tip[1]], "-", color="tab:blue", lw=4, alpha=alpha)
        ax.plot(*tip, "o", color="k", ms=3, alpha=alpha)
    reach = p.l1 + p.l2
    ax.axhline(0.9 * reach, color="gray", ls=":", lw=1, label="0.9 (l1 + l2)")
    ax.set_xlim(-1.1 * reach, 1.1 * reach)
    ax.set_ylim(-1.1 * reach, 1.1 * reach)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    ax.set_title(f"iteration {it.iteration} ({'success' if it.success else 'failure'}), t = 0 … {end:.1f} s")
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def plot_swingup_scores(result: SwingUpResult, path: str | Path) -> Path:
    """Per iteration: the v2 leaderboard score of the executed trial and the planner time, as PNG.

    Parameters
    ----------
    result : SwingUpResult
        Output of :func:`run_pendubot_swingup`.
    path : str or Path
        Output file (.png).

    Returns
    -------
    Path
        The written file.
    """
    trials = _check(result)
    path = Path(path)
    index = [it.iteration for it in trials]
    scores = [0.0 if it.leaderboard is None else it.leaderboard.score for it in trials]
    colors = ["tab:green" if it.success else ("tab:olive" if it.benchmark_success else "tab:red") for it in trials]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    axes[0].bar(index, scores, color=colors)
    axes[0].set_ylim(0.0, 1.0)
    axes[0].set_xlabel("iteration")
    axes[0].set_ylabel("RealAIGym v2 score")
    axes[0].set_title("executed trial (green: success, olive: benchmark only)")
    axes[1].bar([it.iteration for it in result.iterations], [it.planner_time for it in result.iterations],
                color="tab:blue")
    axes[1].set_xlabel("iteration")
    axes[1].set_ylabel("planner time [s]")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
