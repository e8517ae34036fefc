"""One self-contained HTML page for a run, an ensemble or a calibration
(``splitbottom report``): :func:`write_html_report`."""

from analysis.report.build import MAP_SPACING, SECTIONS, write_html_report

__all__ = ["MAP_SPACING", "SECTIONS", "write_html_report"]
