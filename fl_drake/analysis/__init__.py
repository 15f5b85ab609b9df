"""Metrics on records (numpy only, no Drake).

:mod:`fl_drake.analysis.leaderboard` — criteria and v1/v2 scores of the RealAIGym / DFKI pendubot simulation
leaderboard, computed on the record resampled to the benchmark's 2-ms grid, and the robustness protocol's final-state
success check. :mod:`fl_drake.analysis.tracking` — moving RMS, recovery time and peak of a tracking error around a
change (the iiwa payload experiment). :mod:`fl_drake.analysis.uptime` — the global protocol ("v3"): uptime score
above the threshold line and the random reset schedule.
"""

from fl_drake.analysis.leaderboard import (
    BENCHMARK_DT,
    BENCHMARK_T_FINAL,
    CRITERIA,
    LEADERBOARD_WEIGHTS,
    ROBUSTNESS_GOAL,
    ROBUSTNESS_TOLERANCE_V1,
    ROBUSTNESS_TOLERANCE_V2,
    LeaderboardScores,
    benchmark_final_state_success,
    leaderboard_score,
    leaderboard_scores,
    resample_record,
)
from fl_drake.analysis.tracking import moving_rms, peak_after, recovery_time
from fl_drake.analysis.uptime import (
    GLOBAL_RESET_DURATION,
    GLOBAL_RESET_JITTER,
    GLOBAL_RESETS,
    GLOBAL_T_FINAL,
    GlobalResets,
    draw_global_resets,
    uptime_s,
    uptime_score,
)

__all__ = [
    "BENCHMARK_DT",
    "BENCHMARK_T_FINAL",
    "CRITERIA",
    "GLOBAL_RESETS",
    "GLOBAL_RESET_DURATION",
    "GLOBAL_RESET_JITTER",
    "GLOBAL_T_FINAL",
    "LEADERBOARD_WEIGHTS",
    "ROBUSTNESS_GOAL",
    "ROBUSTNESS_TOLERANCE_V1",
    "ROBUSTNESS_TOLERANCE_V2",
    "GlobalResets",
    "LeaderboardScores",
    "benchmark_final_state_success",
    "draw_global_resets",
    "leaderboard_score",
    "leaderboard_scores",
    "moving_rms",
    "peak_after",
    "recovery_time",
    "resample_record",
    "uptime_s",
    "uptime_score",
]
