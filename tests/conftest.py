"""Shared test set-up: a project-local numba cache and the non-interactive matplotlib backend."""
import os
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
os.environ.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".numba_cache"))
os.environ.setdefault("MPLBACKEND", "Agg")
SCENES = ROOT / "experiments" / "scenes"
