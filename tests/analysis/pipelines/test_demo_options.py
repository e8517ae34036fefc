"""The demo's calibration settings: R = DEMO_R unless the user sets R or asks for --quick."""

from analysis.cli.commands import demo as demo_cli
from analysis.cli.main import build_parser
from analysis.pipelines.calibrate import FitOptions
from analysis.pipelines.demo import DEMO_R, demo_options


def test_the_demo_calibrates_at_its_own_R():
    assert demo_options(FitOptions()).settings["R"] == DEMO_R
    assert demo_options(FitOptions(settings={"R": 64})).settings["R"] == 64
    assert "R" not in demo_options(FitOptions(quick=True)).settings
    # other settings are kept
    opts = demo_options(FitOptions(settings={"n_boot": 3}))
    assert opts.settings == {"n_boot": 3, "R": DEMO_R}


def test_the_demo_help_names_the_pipeline_default():
    assert demo_cli.DEMO_R == DEMO_R  # the CLI's copy (kept light) follows the pipeline's
    demo = build_parser()._subparsers._group_actions[0].choices["demo"]
    (r,) = [a for a in demo._actions if a.dest == "R"]
    assert f"default {DEMO_R}," in r.help
