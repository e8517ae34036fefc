"""One self-contained HTML page for a run, an ensemble or a calibration
(``splitbottom report``): :func:`write_html_report`."""

from analysis.htmlreport.build import SECTIONS, write_html_report

__all__ = ["SECTIONS", "write_html_report"]
