"""The Snakefile parses and plans the main job (what `make reproduce` runs)."""
import shutil
import subprocess
import sys
from pathlib import Path

from conftest import GRID_FILE, ROOT


def test_reproduce_all_dry_run_lists_every_product():
    snakemake = Path(sys.executable).with_name("snakemake")
    exe = str(snakemake) if snakemake.exists() else shutil.which("snakemake")
    assert exe, "snakemake is a dependency of the project"
    # A dry run (-n) writes only Snakemake's own metadata (.snakemake/, git-ignored).
    res = subprocess.run([exe, "-n", "reproduce_all", "--cores", "1", "--forceall"], cwd=ROOT, capture_output=True,
                         text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    plan = res.stdout + res.stderr
    for rule in ("kernel_products", "run_verification", "reproduce_all", "rates_table", "claims", "combine_profiles"):
        assert rule in plan
    # every case of the quick profile's selection runs, and every figure with a case in it is drawn
    # (issue 6; the quick profile runs a selection since the grid's profiles carry one)
    from lmcb.analysis.figures import load_figure_specs
    from lmcb.study.grid import Grid

    grid = Grid.load(GRID_FILE)
    cases = grid.cases(grid.profile("quick").selection)
    assert len(cases) >= 17
    for case in cases:
        assert f"results/quick/{case}/record.json" in plan, case
    figures = [f for f, spec in load_figure_specs(GRID_FILE.parent / "figures.yaml").items()
               if any(c in cases for c in spec["cases"])]
    assert len(figures) >= 30
    for fig in figures:
        assert f"results/quick/figures/{fig}.png" in plan, fig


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
