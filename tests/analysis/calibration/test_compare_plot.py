"""The calibration's figures (``calibration.png``, ``profile.png``, ``comparison.png``): their
legends lie outside the axes, so they cover no data point (issue 27: the legend covered the
first, largest w, and the profile's points at small H̃), and their titles, however long, lie
inside the figure and clear of the neighbouring panel (an UNRELIABLE title was cut off)."""

import dataclasses

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from analysis.calibration import CalibrationConfig, calibrate, compare
from tests.support.injected_curve import injected_curve


@pytest.fixture(scope="module")
def result():
    curve = injected_curve(5, 0.3, 3.0, np.geomspace(0.05, 2.5, 20), 0.04, 1, R=128)
    cfg = CalibrationConfig.quick(R=128, H_tilde_range=(4, 6), n_boot=0, n_seed_boot=0,
                                  allow_unreliable=True)
    return calibrate(curve, height_d=15.0, config=cfg)


@pytest.fixture
def saved(monkeypatch):
    """The figures the plot functions save, laid out as written (the real save_figure)."""
    figs = []
    real_save = compare.save_figure

    def keep(fig, path, *a, **k):
        figs.append(fig)
        return real_save(fig, path, *a, **k)

    monkeypatch.setattr(compare, "save_figure", keep)
    return figs


def _renderer(fig):
    return FigureCanvasAgg(fig).get_renderer()


def _assert_legends_below_axes(fig, n):
    renderer = _renderer(fig)
    axes = [ax for ax in fig.axes if ax.get_legend() is not None]
    assert len(axes) == n
    for ax in axes:
        leg = ax.get_legend().get_window_extent(renderer)
        box = ax.get_window_extent(renderer)
        assert leg.y1 <= box.y0, (leg, box)  # below the axes, overlapping none of it
        assert leg.x0 >= 0 and leg.y0 >= 0  # and inside the figure


@pytest.mark.slow
def test_the_calibration_plot_legends_are_outside_the_axes(result, saved, tmp_path):
    assert compare.plot_calibration(result, tmp_path / "calibration.png").exists()
    _assert_legends_below_axes(saved[0], 2)


@pytest.mark.slow
def test_the_profile_plot_legend_is_outside_the_axes(result, saved, tmp_path):
    assert compare.plot_profile(result, tmp_path / "profile.png").exists()
    _assert_legends_below_axes(saved[0], 1)


@pytest.mark.slow
@pytest.mark.parametrize("plot", ["plot_calibration", "plot_comparison"])
def test_a_forced_unreliable_title_stays_inside_the_figure_and_its_panel(result, saved,
                                                                         tmp_path, plot):
    failures = ["the best H̃ lies at the bound of the scanned range (one-sided interval)",
                "χ²/dof = 9.3 above the threshold 3 of a correct model at N = 4"]
    bad = dataclasses.replace(result, reliable=False, failures=failures)
    getattr(compare, plot)(bad, tmp_path / "plot.png")
    fig = saved[0]
    renderer = _renderer(fig)
    page = fig.bbox
    titled = [ax for ax in fig.axes if ax.get_title()]
    assert "UNRELIABLE (forced)" in titled[0].get_title()
    for ax in titled:
        t = ax.title.get_window_extent(renderer)
        assert page.x0 <= t.x0 and t.x1 <= page.x1 and t.y1 <= page.y1, (plot, t, page)
        for other in titled:  # clear of the other panel's title
            if other is not ax and other.title.get_window_extent(renderer).overlaps(t):
                raise AssertionError(f"{plot}: titles overlap")
