# The grid, the profile and the paths every rule shares.
import os
import sys
from pathlib import Path

from lmcb.study.grid import Grid, GridError
from lmcb.analysis.figures import load_figure_specs
from lmcb.engine import scene as scene_mod
from lmcb.engine.scene import load_yaml
from lmcb.study import record as record_mod

GRID = Grid.load(config["grid"])
try:
    GRID.profile(config["profile"])
except GridError as exc:
    sys.exit(f"config profile: {exc}")
PROFILE = config["profile"]
RESULTS = config["results"]
OUT = f"{RESULTS}/{PROFILE}"
SELECTION = GRID.profile(PROFILE).selection if config["selection"] == "profile" else config["selection"]
try:
    CASES = GRID.cases(SELECTION)
except GridError as exc:
    sys.exit(f"config selection: {exc}")
FIGURES = load_figure_specs(config["figures"])
REPORTS = load_yaml(Path(config["reports"]).read_text())
DB_URL = config["db_url"] or f"sqlite:///{RESULTS}/lmcb.sqlite"
RECORD = config["record"]


def from_record(kind):
    """Whether recorded runs of ``kind`` (a profile name, or "calibration") are restored, not run."""
    value = str(config["from_record"]).lower()
    return kind in ("paper", "calibration") if value == "auto" else value == "true"

from lmcb.engine.provenance import code_version

if code_version().endswith(".dirty"):
    # Runs record the code version; results of a tree with uncommitted edits cannot be traced to a commit.
    print(f"lmcb: WARNING: the working tree has uncommitted changes; runs will be recorded as code version "
          f"{code_version()} (commit, or run from a clean `git worktree`, for results of record)", file=sys.stderr)

wildcard_constraints:
    case=r"[a-z0-9_.+-]+",
    profile=r"[a-z0-9_]+",


def case_dir(case, profile=PROFILE):
    return f"{RESULTS}/{profile}/{case}"


def datasets_of(cases, profile=PROFILE):
    return [f"{case_dir(c, profile)}/profiles.nc" for c in cases]


def run_logged(cmd, log_path, history_path, env):
    """Run ``cmd``, its output to the job's log and appended to ``history_path``; raise if it fails.

    Snakemake empties a job's log before rerunning the job, so the log of a resumed run holds its
    last leg only; the history (not an output, never removed) keeps every leg, each headed by the
    time it started.
    """
    import subprocess
    import time

    with open(log_path, "w") as log, open(history_path, "a") as history:
        history.write(f"=== {time.strftime('%Y-%m-%d %H:%M:%S')} {' '.join(map(str, cmd))}\n")
        proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=env)
        for line in proc.stdout:
            for out in (log, history):
                out.write(line)
                out.flush()
        if proc.wait() != 0:
            raise subprocess.CalledProcessError(proc.returncode, cmd)


def run_scene_job(scene_yaml, run_dir, log_path, threads):
    """``lmcb run`` of a resolved scene in ``run_dir`` (its case.yaml), resuming a checkpoint of the
    same scene; a health failure is a result (record.json says failed), an interrupt or a bad scene
    is not."""
    Path(run_dir).mkdir(parents=True, exist_ok=True)
    scene_file = Path(run_dir) / "case.yaml"
    scene_file.write_text(scene_yaml)
    run_logged(["lmcb", "run", str(scene_file), "--out", str(run_dir), "--resume-if-same", "--failure-ok"],
               log_path, Path(run_dir) / "history.log", {**os.environ, "NUMBA_NUM_THREADS": str(threads)})


def one_of(names):
    """A wildcard constraint matching exactly these names (an empty list matches nothing)."""
    import re

    return "|".join(re.escape(n) for n in names) or "(?!)"
