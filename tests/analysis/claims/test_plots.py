"""The claims' figures draw the curves they are given and the estimators' quantities: the
decrease's γ_on and γ_end, the reversal panels' w0 of both branches, jump, window slopes and
ringed pairs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from analysis.claims import estimators as est
from analysis.claims.measure import Curve, CurveSet
from analysis.claims.plots import (
    Branch,
    decrease_figure,
    plot_decrease,
    plot_reversal,
    reversal_figure,
    reversal_panels_figure,
)
from analysis.claims.table import Material

G = np.geomspace(0.02, 3.0, 40)


def _curve(w0: float, w_s: float, seed: int, err: bool = True) -> Curve:
    rng = np.random.default_rng(seed)
    w = w_s + (w0 - w_s) * np.exp(-G / 0.3) + 0.05 * rng.standard_normal(G.size)
    return Curve(G, w, w_s, np.full(G.size, 0.1) if err else None)


def _data_lines(ax):
    """The lines of the errorbars (marker 'o', drawn with lines)."""
    return [ln for ln in ax.get_lines() if ln.get_marker() == "o" and ln.get_linestyle() == "-"]


def test_the_decrease_draws_each_curve_and_its_onset_and_end():
    forward = {"beads": Branch(_curve(7, 4, 1), 4), "corundum": Branch(_curve(6, 3, 2, False), 3)}
    ax = decrease_figure(forward).axes[0]
    lines = _data_lines(ax)
    assert len(lines) == 2
    for ln, b in zip(lines, forward.values(), strict=True):
        np.testing.assert_array_equal(ln.get_xdata(), b.curve.gamma)
        np.testing.assert_array_equal(ln.get_ydata(), b.curve.w)
        on, end = est.decrease_strains(b.curve.gamma, b.curve.w, b.curve.w_s)
        assert math.isfinite(on) and math.isfinite(end)
        marks = {ln2.get_linestyle(): ln2.get_xdata()[0] for ln2 in ax.get_lines()
                 if ln2.get_color() == ln.get_color() and ln2 is not ln}
        assert marks == {":": on, "--": end}
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["beads (N = 4), w_s = 4.00 d", "corundum (N = 3), w_s = 3.00 d"]


def test_the_reversal_panels_show_the_estimators_quantities_and_ring_the_pairs():
    fwd, rev = _curve(7, 4, 3), _curve(5, 4, 4)
    ringed = np.zeros(G.size, bool)
    ringed[[2, 5]] = True
    pairs = {"beads": (Branch(fwd, 4), Branch(rev, 4, ringed)),
             "rods": (Branch(_curve(8, 5, 5), 2), None)}  # no reversed branch: no panel
    fig = reversal_panels_figure(pairs)
    (ax,) = fig.axes
    title = ax.get_title()
    jump = est.reversal_jump(rev.gamma, rev.w, fwd.gamma, fwd.w)
    plateau = est.slope(rev.gamma, rev.w, *est.PLATEAU)
    assert title.startswith(f"beads: w0 forward {est.initial_width(fwd.gamma, fwd.w):.2f} d")
    assert f"(jump {jump:+.2f} d)" in title and f"dw/dγ {plateau:+.2f} d on [0.1, 0.5]" in title
    rings = [ln for ln in ax.get_lines() if ln.get_markerfacecolor() == "none"]
    assert [ln.get_xdata().size for ln in rings] == [2]  # the forward branch rings none
    np.testing.assert_array_equal(rings[0].get_xdata(), G[[2, 5]])
    with pytest.raises(ValueError, match="no material with a reversed branch"):
        reversal_panels_figure({"rods": pairs["rods"]})
    # the pipeline's reversal figure: the reversed branch only, the forward w0 dashed
    ax = reversal_figure(pairs).axes[0]
    (line,) = _data_lines(ax)
    np.testing.assert_array_equal(line.get_ydata(), rev.w)
    (w0,) = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    assert w0.get_ydata()[0] == est.initial_width(fwd.gamma, fwd.w)


def test_the_pipelines_figures_are_written_from_its_materials(tmp_path):
    data = {"beads": Material(CurveSet(_curve(7, 4, 6), [_curve(7, 4, 7)] * 3),
                              CurveSet(_curve(5, 4, 8), [_curve(5, 4, 9)] * 3))}
    for fn, name in ((plot_decrease, "decrease.png"), (plot_reversal, "reversal.png")):
        path = fn(data, tmp_path / name)
        assert path == tmp_path / name and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
