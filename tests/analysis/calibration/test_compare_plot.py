"""The calibration plot (``calibration.png``): its legends lie outside the axes, so they
cover no data point (issue 27: the legend covered the first, largest w)."""

import numpy as np
import pytest
from matplotlib.backends.backend_agg import FigureCanvasAgg

from analysis.calibration import CalibrationConfig, calibrate, compare
from tests.support.injected_curve import injected_curve


@pytest.mark.slow
def test_the_calibration_plot_legends_are_outside_the_axes(tmp_path, monkeypatch):
    curve = injected_curve(5, 0.3, 3.0, np.geomspace(0.05, 2.5, 20), 0.04, 1, R=128)
    cfg = CalibrationConfig.quick(R=128, H_tilde_range=(4, 6), n_boot=0, n_seed_boot=0,
                                  allow_unreliable=True)
    result = calibrate(curve, height_d=15.0, config=cfg)
    saved = {}
    real_save = compare.save_figure

    def keep(fig, path, *a, **k):  # the real save, keeping the figure to measure it
        saved["fig"] = fig
        return real_save(fig, path, *a, **k)

    monkeypatch.setattr(compare, "save_figure", keep)
    assert compare.plot_calibration(result, tmp_path / "calibration.png").exists()
    fig = saved["fig"]
    renderer = FigureCanvasAgg(fig).get_renderer()  # the layout save_figure made
    axes = [ax for ax in fig.axes if ax.get_legend() is not None]
    assert len(axes) == 2
    for ax in axes:
        leg = ax.get_legend().get_window_extent(renderer)
        box = ax.get_window_extent(renderer)
        assert leg.y1 <= box.y0, (leg, box)  # below the axes, overlapping none of it
        assert leg.x0 >= 0 and leg.y0 >= 0  # and inside the figure
