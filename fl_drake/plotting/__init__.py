"""Figures drawn from result objects or results files (no simulation, no diagram building here)."""

from fl_drake.plotting.iiwa import plot_fig2_analogue, plot_payload_change, plot_rms_bars
from fl_drake.plotting.pendubot import plot_swingup_frames, plot_swingup_iterations, plot_swingup_scores
from fl_drake.plotting.robustness import plot_condition_curves, plot_robustness_bars

__all__ = [
    "plot_condition_curves",
    "plot_fig2_analogue",
    "plot_payload_change",
    "plot_rms_bars",
    "plot_robustness_bars",
    "plot_swingup_frames",
    "plot_swingup_iterations",
    "plot_swingup_scores",
]
