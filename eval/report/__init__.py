"""Markdown reports of a sweep with tables, plots and pictures (``recon-report``)."""

from eval.report.cli import main
from eval.report.document import Report, ReportOptions, write_report

__all__ = ["Report", "ReportOptions", "main", "write_report"]
