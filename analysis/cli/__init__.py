"""The ``splitbottom`` command line: parsing and printing only.

``main.py`` holds the argparse tree and the entry point, ``commands/*.py`` one module per
command (each a thin layer over library functions), ``_progress.py`` the tqdm bars,
``_contract.py`` what every parser shares (``-v``/``-q``, ``--version``, help without markup,
the exit codes; ``docs/cli.rst`` states the contract).  No library
module imports this package.
"""

from analysis.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
