"""``python -m analysis.cli``: the ``splitbottom`` command."""

import sys

from analysis.cli import main

if __name__ == "__main__":
    sys.exit(main())
