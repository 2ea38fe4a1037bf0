"""Figures and the HTML report of the paper study."""

from .figures import make_figures
from .html import write_report

__all__ = ["make_figures", "write_report"]
