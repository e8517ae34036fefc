"""The build's one hook: the commit the package is built from, written into it as
``splitbase/_build.json`` (read by :func:`splitbase.buildinfo.commit`, so that an installed
wheel's ``splitbottom --version`` and benchmark records name their commit without git).

Everything else is declared in pyproject.toml.  From a git checkout the commit is git's; an
sdist carries the file (written into its tree here), so a wheel built from the sdist keeps it.
"""

import json
import sys
from pathlib import Path

from setuptools import setup
from setuptools.command.build_py import build_py
from setuptools.command.sdist import sdist

ROOT = Path(__file__).resolve().parent
sys.path.insert(0, str(ROOT / "splitbase"))  # buildinfo alone (splitbase imports nothing at
import buildinfo  # noqa: E402  # build time that the build environment may lack)

sys.path.pop(0)
TARGET = Path("splitbase") / buildinfo.BUILD_FILE


def _write(base: Path) -> None:
    info = buildinfo.git_commit(ROOT)
    if info is None:  # not a checkout: an sdist's tree, whose file build_py copied already
        return
    (base / TARGET).parent.mkdir(parents=True, exist_ok=True)
    (base / TARGET).write_text(json.dumps({k: info[k] for k in ("commit", "commit_short",
                                                                 "dirty")}) + "\n")


class BuildPy(build_py):
    def run(self):
        super().run()
        if not self.editable_mode:  # an editable install runs from the checkout: git
            _write(Path(self.build_lib))


class Sdist(sdist):
    def make_release_tree(self, base_dir, files):
        super().make_release_tree(base_dir, files)
        _write(Path(base_dir))


setup(cmdclass={"build_py": BuildPy, "sdist": Sdist})
