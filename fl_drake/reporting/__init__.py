"""Reporting: every results table, report and README figure of fl_drake, rendered in one place.

It sits above experiments and plotting (it reads result objects and metrics files; nothing below imports it).
"""

from fl_drake.reporting.tables import format_number, markdown_table

__all__ = ["format_number", "markdown_table"]
