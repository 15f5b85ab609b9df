"""Figures drawn from result objects (no simulation here)."""

from fl_drake.plotting.iiwa import (
    plot_fig2_analogue,
    plot_rms_bars,
    write_meshcat_html,
)
from fl_drake.plotting.pendubot import (
    plot_swingup_frames,
    plot_swingup_iterations,
    write_swingup_html,
)

__all__ = [
    "plot_fig2_analogue",
    "plot_rms_bars",
    "plot_swingup_frames",
    "plot_swingup_iterations",
    "write_meshcat_html",
    "write_swingup_html",
]
