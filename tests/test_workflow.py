"""The Snakefile parses and plans the main job (what `make reproduce` runs)."""
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import GRID_FILE, ROOT


def _snakemake(*args):
    snakemake = Path(sys.executable).with_name("snakemake")
    exe = str(snakemake) if snakemake.exists() else shutil.which("snakemake")
    assert exe, "snakemake is a dependency of the project"
    # A dry run (-n) writes only Snakemake's own metadata (.snakemake/, git-ignored).
    res = subprocess.run([exe, "-n", *args, "--cores", "1", "--forceall"], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout + res.stderr


def test_reproduce_all_dry_run_lists_every_product():
    """The default (quick) profile runs its selection and draws every figure with a case in it."""
    from lmcb.analysis.figures import load_figure_specs
    from lmcb.study.grid import Grid

    plan = _snakemake("reproduce_all")
    for rule in ("kernel_products", "run_verification", "reproduce_all", "rates_table", "claims", "combine_profiles"):
        assert rule in plan
    grid = Grid.load(GRID_FILE)
    quick = grid.cases(grid.profile("quick").selection)
    for case in grid.cases("paper"):
        assert (f"results/quick/{case}/record.json" in plan) == (case in quick), case
    for fig, spec in load_figure_specs(ROOT / "experiments" / "figures.yaml").items():
        assert (f"results/quick/figures/{fig}.png" in plan) == any(c in quick for c in spec["cases"]), fig


def test_paper_profile_plans_every_case_and_figure():
    from lmcb.study.grid import Grid

    plan = _snakemake("reproduce_all", "--config", "profile=paper", "from_record=false")
    for case in Grid.load(GRID_FILE).cases("paper"):
        assert f"results/paper/{case}/record.json" in plan, case
    for k in range(1, 40):
        assert f"results/paper/figures/fig{k:02d}.png" in plan


def _producers(plan: str) -> dict:
    """{output file: rule} of a dry run's job blocks ('rule NAME:' or 'localrule NAME:', then 'output: ...')."""
    out, rule = {}, None
    for line in plan.splitlines():
        head = line.strip()
        if head.startswith(("rule ", "localrule ")) and head.endswith(":"):
            rule = head.split()[1].rstrip(":")
        elif head.startswith("output:") and rule:
            for f in head[len("output:"):].split(","):
                out[f.strip()] = rule
    return out


def test_calibration_restores_recorded_runs_and_runs_the_others():
    from lmcb.study import calibration, record

    spec = calibration.load(ROOT / "experiments" / "calibration.yaml")
    recorded = set(record.recorded(ROOT / "results-of-record", "calibration"))
    assert recorded, "results-of-record holds calibration runs"
    made = _producers(_snakemake("calibration"))
    assert made["results/calibration/calibration.md"] == "calibration"
    for reading, case in calibration.runs(spec):
        name = f"{reading}/{case}"
        expected = "calibration_restore" if name in recorded else "calibration_run"
        assert made[f"results/calibration/{name}/record.json"] == expected, name
    made = _producers(_snakemake("calibration", "--config", "from_record=false"))
    for reading, case in calibration.runs(spec):
        assert made[f"results/calibration/{reading}/{case}/record.json"] == "calibration_run"
    # Another study is named by its file: its own results folder and records.
    other = ROOT / "experiments" / "calibration_eos_damping.yaml"
    made = _producers(_snakemake("calibration", "--config", f"calibration={other.relative_to(ROOT)}"))
    assert made["results/calibration_eos_damping/calibration.md"] == "calibration"
    recorded = set(record.recorded(ROOT / "results-of-record", "calibration_eos_damping"))
    for reading, case in calibration.runs(calibration.load(other)):
        name = f"{reading}/{case}"
        expected = "calibration_restore" if name in recorded else "calibration_run"
        assert made[f"results/calibration_eos_damping/{name}/record.json"] == expected, name


def test_reproduce_hyphen_all_is_the_same_target_and_lint_is_clean():
    """`snakemake reproduce-all` (the name users type) plans what reproduce_all does; --lint is clean
    (issue 28); the grid plans at every profile without --cores (a cluster run gives none)."""
    snakemake = Path(sys.executable).with_name("snakemake")
    exe = str(snakemake) if snakemake.exists() else shutil.which("snakemake")
    plans = {}
    for target in ("reproduce-all", "reproduce_all"):
        res = subprocess.run([exe, "-n", target, "--forceall", "--config", "profile=smoke", "--quiet", "rules"],
                             cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stderr[-2000:]
        plans[target] = sorted(line.split()[0] for line in res.stdout.splitlines()
                               if line.strip() and not line.startswith(("job", "-", "total", "reproduce")))
    assert plans["reproduce-all"] == plans["reproduce_all"] and "run_case" in plans["reproduce-all"]
    lint = subprocess.run([exe, "--lint"], cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert lint.returncode == 0 and "Congratulations" in lint.stdout + lint.stderr, (lint.stdout + lint.stderr)[-3000:]
