# The grid, the profile and the paths every rule shares.
import os
import sys
from pathlib import Path

from engine.grid import Grid, GridError
from analysis.figures import load_figure_specs
from engine.scene import load_yaml

GRID = Grid.load(config["grid"])
try:
    GRID.profile(config["profile"])
except GridError as exc:
    sys.exit(f"config profile: {exc}")
PROFILE = config["profile"]
RESULTS = config["results"]
OUT = f"{RESULTS}/{PROFILE}"
CASES = GRID.cases(config["selection"])
FIGURES = load_figure_specs(config["figures"])
REPORTS = load_yaml(Path(config["reports"]).read_text())
DB_URL = config["db_url"] or f"sqlite:///{RESULTS}/lmcb.sqlite"

wildcard_constraints:
    case=r"[a-z0-9_.+-]+",
    profile=r"[a-z0-9_]+",


def case_dir(case, profile=PROFILE):
    return f"{RESULTS}/{profile}/{case}"


def datasets_of(cases, profile=PROFILE):
    return [f"{case_dir(c, profile)}/profiles.nc" for c in cases]
