# The grid, the profile, the paths every rule shares, and every helper function of the workflow
# (the rules files hold rules only: `snakemake --lint`). The jobs' own code is lmcb.study.jobs.
import os
import sys
from pathlib import Path

from lmcb.caseid import CHOICE_PATTERN
from lmcb.analysis.figures import load_figure_specs
from lmcb.engine import scene as scene_mod
from lmcb.engine.provenance import code_version
from lmcb.engine.scene import load_yaml
from lmcb.study import calibration as calibration_mod
from lmcb.study import jobs as jobs_mod
from lmcb.study import record as record_mod
from lmcb.study.accuracy_cost import job_path, jobs as ac_jobs, load_study, scene_overrides
from lmcb.study.grid import Grid, GridError

# The rules call `lmcb`: the one installed beside the Python that runs Snakemake comes first on PATH,
# so that `.venv/bin/snakemake ...` works without activating the venv (a conda environment of
# --software-deployment-method conda is activated in front of it, and wins).
os.environ.update(PATH=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))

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
RESOURCES = jobs_mod.load_resources(config["resources"])
# One environment for every rule (--software-deployment-method conda); paths are relative to the
# rules files.
ENV = "../envs/lmcb.yaml"
# Captions of the report (snakemake --report results/report.html), relative to the rules files.
CAPTIONS = "../report"

KERNEL_OUT = f"{RESULTS}/kernels"
VERIFY_OUT = f"{RESULTS}/verification"
STABILITY_OUT = f"{RESULTS}/stability"

AC_STUDY_FILE = config["accuracy_cost"]
AC_STUDY = load_study(AC_STUDY_FILE)
AC_OUT = f"{OUT}/accuracy_cost"
AC_JOBS = ac_jobs(AC_STUDY, PROFILE)

CALIBRATION = calibration_mod.load(config["calibration"])
# A calibration study is named by its file (experiments/calibration.yaml: "calibration"): its runs go
# to results/<name>/ and are recorded as results-of-record/<name>/<reading>/<case>.
CALIB_NAME = calibration_mod.study_name(config["calibration"])
CALIB_OUT = f"{RESULTS}/{CALIB_NAME}"
CALIB_RUNS = [f"{r}/{c}" for r, c in calibration_mod.runs(CALIBRATION)]

if code_version().endswith(".dirty"):
    # Runs record the code version; results of a tree with uncommitted edits cannot be traced to a commit.
    print(f"lmcb: WARNING: the working tree has uncommitted changes; runs will be recorded as code version "
          f"{code_version()} (commit, or run from a clean `git worktree`, for results of record)", file=sys.stderr)

wildcard_constraints:
    case=r"[a-z0-9_.+-]+",
    profile=r"[a-z0-9_]+",


def from_record(kind):
    """Whether recorded runs of ``kind`` (a profile name, or "calibration") are restored, not run.

    ``auto`` restores every kind but smoke, whose runs take seconds and are what CI exercises."""
    value = str(config["from_record"]).lower()
    return kind != "smoke" if value == "auto" else value == "true"


# A recorded run (results-of-record/<profile>/<case>, lmcb.study.record) is restored, not run.
# A record of another scene than the one its case resolves to today (the case was edited) is rerun,
# and said so.
def _current_records(prefix, scene_of):
    current = []
    for name in record_mod.recorded(RECORD, prefix):
        try:
            same = record_mod.ran_scene(RECORD, f"{prefix}/{name}", scene_of(name))
        except (GridError, ValueError, KeyError):
            same = False
        if same:
            current.append(name)
        else:
            print(f"lmcb: {RECORD}/{prefix}/{name} ran another scene than its case's today; it is rerun, "
                  f"not restored", file=sys.stderr)
    return current


def _calibration_scene_of(name):
    reading, case = name.split("/", 1)
    return scene_mod.dump(calibration_mod.reading_scene(GRID, CALIBRATION, reading, case))


RECORDED_CASES = _current_records(PROFILE, lambda case: GRID.scene_yaml(case, PROFILE)) \
    if from_record(PROFILE) else []
CALIB_RECORDED = [n for n in _current_records(CALIB_NAME, _calibration_scene_of) if n in CALIB_RUNS] \
    if from_record("calibration") else []


def case_dir(case, profile=PROFILE):
    return f"{RESULTS}/{profile}/{case}"


def datasets_of(cases, profile=PROFILE):
    return [f"{case_dir(c, profile)}/profiles.nc" for c in cases]


def one_of(names):
    """A wildcard constraint matching exactly these names (an empty list matches nothing)."""
    import re

    return "|".join(re.escape(n) for n in names) or "(?!)"


def resolved_scene(wildcards):
    """The case's resolved scene: a param, so editing the case reruns it (and only it)."""
    try:
        return GRID.scene_yaml(wildcards.case, wildcards.profile)
    except GridError as exc:
        raise ValueError(f"run_case: {exc}") from None


def calibration_scene(wildcards):
    """The run's resolved scene: a param, so editing a reading reruns its runs only."""
    return scene_mod.dump(calibration_mod.reading_scene(GRID, CALIBRATION, wildcards.reading, wildcards.case))


def ac_job_spec(wildcards):
    """The job's resolved scene overrides: a param, so that editing one choice reruns its jobs only."""
    return repr(scene_overrides(AC_STUDY, wildcards.choice, wildcards.problem, wildcards.res, wildcards.profile))


def ac_bench_spec(wildcards):
    """The benchmark's settings and choices: a param, so that editing them reruns it."""
    choices = list(dict.fromkeys(c for c, _, _ in ac_jobs(AC_STUDY, wildcards.profile)))
    return repr((AC_STUDY["profiles"][wildcards.profile]["bench"], choices))


def run_resources(case, profile):
    """threads, mem_mb and runtime of one SPH run (workflow/resources.yaml; threads_per_case overrides)."""
    return jobs_mod.job_resources(RESOURCES, case, profile, config["threads_per_case"])


def case_resource(name):
    """A resource of a case's run (the run_case rule) as Snakemake asks for it, a function of the job's wildcards."""
    return lambda wildcards: run_resources(wildcards.case, wildcards.profile)[name]


def calibration_resource(name):
    """A resource of a calibration run (rule calibration_run), the case at the calibration's profile."""
    return lambda wildcards: run_resources(wildcards.case, CALIBRATION["profile"])[name]


def output_dir(name):
    """A param: the folder of the rule's output ``name`` (named from the output, not hardcoded)."""
    return lambda wildcards, output: str(Path(output[name]).parent)


def input_dir(name):
    """A param: the folder of the rule's input ``name``."""
    return lambda wildcards, input: str(Path(input[name][0] if not isinstance(input[name], str) else input[name]).parent)


def results_root(wildcards):
    """A param: the results root, which the claims and comparison commands search for the cases."""
    return RESULTS


def rst_text(text):
    """``text`` escaped for a reStructuredText caption (workflow/report/*.rst): * ` | _ \\ are markup there."""
    import re

    return re.sub(r"([\\*`|_])", r"\\\1", " ".join(str(text).split()))


def local_cores(wildcards):
    """Every core of a local run (--cores), one job's worth on a cluster: the workflow's cores are
    read when a job is planned, never at parse time (a cluster run gives no --cores)."""
    # (a job's own Snakemake on a cluster node has unbounded cores: the node's CPUs bound it)
    return max(1, min(workflow.resource_settings.cores or 1, os.cpu_count() or 1))
