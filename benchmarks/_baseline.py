"""Another source tree's band model, importable beside this one, for side-by-side timings.

``import_band_model("/work/main")`` copies ``<tree>/bandmodel`` to a temporary directory as the
package ``bandmodel_baseline`` (its absolute imports of ``bandmodel`` rewritten) and imports it:
both kernels then run in one process, interleaved, on the same machine state, so that their
ratio is meaningful on a noisy shared machine.  The copy compiles into its own numba cache
entries (its own package path).
"""

from __future__ import annotations

import importlib
import re
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

NAME = "bandmodel_baseline"


def import_band_model(tree: str | Path, name: str = NAME):
    """The module ``<tree>/bandmodel`` imported as ``name``; also its git commit (or None)."""
    src = Path(tree).resolve() / "bandmodel"
    if not (src / "__init__.py").is_file():
        raise SystemExit(f"--baseline: {tree} has no bandmodel/__init__.py")
    root = Path(tempfile.mkdtemp(prefix="bench_baseline_"))
    dest = root / name
    shutil.copytree(src, dest, ignore=shutil.ignore_patterns("__pycache__"))
    for f in dest.glob("*.py"):
        text = re.sub(r"\bbandmodel\.", f"{name}.", f.read_text())
        f.write_text(re.sub(r"\bfrom bandmodel import\b", f"from {name} import", text))
    sys.path.insert(0, str(root))
    try:
        commit = subprocess.run(["git", "-C", str(tree), "rev-parse", "HEAD"], check=True,
                                capture_output=True, text=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        commit = None
    return importlib.import_module(name), commit
