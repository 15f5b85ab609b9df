"""Reporting: every results table, report and README figure of fl_drake, rendered in one place.

It sits above experiments and plotting: it reads result objects and metrics files, and :func:`reproduce` runs the
experiments of the report; nothing below imports it. Tables: :mod:`~fl_drake.reporting.iiwa`,
:mod:`~fl_drake.reporting.pendubot` (all rendered from JSON-ready metrics with :func:`markdown_table`); README
blocks: :mod:`~fl_drake.reporting.readme`.
"""

from fl_drake.reporting.readme import readme_drift, update_readme
from fl_drake.reporting.reproduce import ReproduceConfig, ReproduceResult, report_tables, reproduce
from fl_drake.reporting.tables import format_number, markdown_table

__all__ = [
    "ReproduceConfig",
    "ReproduceResult",
    "format_number",
    "markdown_table",
    "readme_drift",
    "report_tables",
    "reproduce",
    "update_readme",
]
