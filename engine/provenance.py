"""Code version and provenance of a run (what records and snapshots carry)."""
from __future__ import annotations

import subprocess
from functools import lru_cache
from importlib import metadata
from pathlib import Path

# The checkout this code runs from, if any: git is asked about the code's own folder (no data is
# looked up here); installed outside a checkout, git finds no repository and the version is the
# package's alone.
REPO = Path(__file__).resolve().parent.parent


@lru_cache(maxsize=1)
def code_version() -> str:
    """``<package version>+g<commit>[.dirty]`` from git when available, else the package version."""
    try:
        base = metadata.version("lmcb")
    except metadata.PackageNotFoundError:
        base = "0+unknown"
    try:
        sha = subprocess.run(["git", "-C", str(REPO), "rev-parse", "--short=12", "HEAD"], capture_output=True,
                             text=True, timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(REPO), "status", "--porcelain", "--untracked-files=no"],
                               capture_output=True, text=True, timeout=5, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return base
    return f"{base}+g{sha}" + (".dirty" if dirty else "")
