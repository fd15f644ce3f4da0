"""The IRL report: figures (paper Figs. 4-9) and metrics tables from run directories."""
from .build import build_report, rounds_table
from .runs import ReportError, Run, find_runs, load_run

__all__ = ["ReportError", "Run", "build_report", "find_runs", "load_run", "rounds_table"]
