"""Sphinx configuration of the splitbottom documentation.

Build with ``make docs`` (``sphinx-build -b html docs docs/_build/html``); ``make test`` builds
it with warnings as errors (``-W --keep-going``).  Generated sources (``api/``,
``auto_examples/``) are written into ``docs/`` at build time and are not committed.
"""

from __future__ import annotations

import os
import re
import shutil
import sys
from pathlib import Path

from sphinx.util import logging

logger = logging.getLogger("splitbottom.docs")

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(DOCS / "_ext"))

# gallery examples and autodoc import matplotlib: never open a window
os.environ.setdefault("MPLBACKEND", "Agg")

project = "splitbottom"
author = "the splitbottom developers"
copyright = "the splitbottom developers, MIT licence"
release = version = "0.1.0"

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",  # MathJax 3 copied into _static/: formulas render with no network
    "sphinx.ext.viewcode",
    "numpydoc",
    "sphinx_gallery.gen_gallery",
    "sphinxarg.ext",  # the command-line reference: every command from the real parser
    "splitbottom_cli",  # ... its options as tables (the argparse-table directive)
    "sphinxcontrib.programoutput",  # tutorial.rst: its commands run when the docs are built
    "matplotlib.sphinxext.plot_directive",  # science pages: figures drawn when the docs build
    "splitbottom_schema",
    "splitbottom_bench",
]

# the ``plot`` directive of the science pages: the figure alone, no source or format links
plot_include_source = False
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 110)]

templates_path = ["_templates"]
exclude_patterns = ["_build", "examples", "Thumbs.db", ".DS_Store", "**.ipynb_checkpoints",
                    "sg_execution_times.rst", "auto_examples/sg_execution_times.rst",
                    "auto_examples/*.ipynb", "auto_examples/*.py", "auto_examples/*.zip",
                    "auto_examples/*.json", "auto_examples/*.md5"]
default_role = "literal"  # `x` in prose is code, as in the docstrings' plain backticks
nitpicky = False
# quotes and ellipses only: "--ensemble" in a help text must not become an en dash
smartquotes_action = "qe"

# -- API reference: autosummary over the three packages, numpydoc docstrings ------------------
autosummary_generate = True
autosummary_generate_overwrite = True
autosummary_imported_members = False
autosummary_ignore_module_all = False
autodoc_default_options = {"members": True, "show-inheritance": True}
autodoc_member_order = "bysource"
autodoc_typehints = "none"  # numpydoc's Parameters sections carry the types
autodoc_inherit_docstrings = False  # pydantic/dataclass bases must not leak their docstrings
autoclass_content = "class"
numpydoc_show_class_members = False  # members are documented by autodoc, not as tables
numpydoc_show_inherited_class_members = False
numpydoc_class_members_toctree = False
numpydoc_validation_checks: set[str] = set()  # no style validation at build time
numpydoc_xref_param_type = False
numpydoc_attributes_as_param_list = True

# -- Gallery of runnable examples --------------------------------------------------------------
sphinx_gallery_conf = {
    "examples_dirs": ["examples"],
    "gallery_dirs": ["auto_examples"],
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "within_subsection_order": "FileNameSortKey",
    "matplotlib_animations": False,
    "image_scrapers": ("matplotlib",),
    "reset_modules": ("matplotlib",),
    "abort_on_example_error": True,
    "show_memory": False,
    "run_stale_examples": False,
    "plot_gallery": "True",
    # the timing pages load DataTables and jQuery from CDNs: the site must work offline
    "write_computation_times": False,
    # no repr of a block's last expression (a stray "<matplotlib.legend.Legend ...>" line)
    "capture_repr": (),
}

# -- HTML --------------------------------------------------------------------------------------
html_theme = "pydata_sphinx_theme"
html_title = "splitbottom"
html_static_path = ["_static"]
html_css_files = ["splitbottom.css"]  # _static/splitbottom.css
html_show_sourcelink = False
html_theme_options = {
    "navigation_depth": 3,
    "show_toc_level": 2,
    "navbar_align": "left",
    "secondary_sidebar_items": ["page-toc"],
    "footer_start": ["copyright"],
    "footer_end": ["sphinx-version"],
}
html_context = {"default_mode": "light"}
# the whole table of contents in the left sidebar of every page (_templates/sidebar-nav-full.html)
html_sidebars = {"**": ["sidebar-nav-full"]}

# -- The tutorial: its commands run at every build --------------------------------------------
#: Where tutorial.rst's commands run (``:cwd: /_build/tutorial``), emptied at every build, so
#: that the page shows what its commands do from nothing.  It runs LIGGGHTS (about a minute).
TUTORIAL_DIR = DOCS / "_build" / "tutorial"
shutil.rmtree(TUTORIAL_DIR, ignore_errors=True)
TUTORIAL_DIR.mkdir(parents=True)
# `splitbottom` of the environment that builds the docs, also when it is not activated
os.environ["PATH"] = str(Path(sys.executable).parent) + os.pathsep + os.environ.get("PATH", "")
os.environ.pop("SPLITBOTTOM_PROGRESS", None)  # no bars in the page


def _tutorial_is_always_outdated(app, env, added, changed, removed):
    """Read tutorial.rst at every build, with no cached outputs, so that its commands run in
    the emptied :data:`TUTORIAL_DIR` in their order (each uses the results of the ones before)."""
    getattr(env, "programoutput_cache", {}).clear()
    return ["tutorial"] if "tutorial" in env.found_docs else []


_REMOTE = re.compile(r'<(?:script|link|img)\b[^>]*\b(?:src|href)="(?:https?:)?//[^"]*"')


def _no_remote_assets(app, exc):
    """The site must work offline (clusters, trains): a page that loads a script, style sheet or
    image from the network is a warning, an error under ``-W``."""
    if exc is not None or app.builder.format != "html":
        return
    for page in sorted(Path(app.outdir).rglob("*.html")):
        for tag in _REMOTE.findall(page.read_text(errors="replace")):
            logger.warning("%s loads %s from the network", page.relative_to(app.outdir), tag)


def setup(app):
    app.connect("env-get-outdated", _tutorial_is_always_outdated)
    app.connect("build-finished", _no_remote_assets)


# -- Generated reference pages -----------------------------------------------------------------
#: Where the benchmark results are read from (see benchmarks/_results.py).
splitbottom_bench_results = str(ROOT / "benchmarks" / "results")
