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
    # every case of the paper selection runs, and every figure of the paper is drawn (issue 6)
    from lmcb.study.grid import Grid

    for case in Grid.load(GRID_FILE).cases("paper"):
        assert f"results/quick/{case}/record.json" in plan, case
    for k in range(1, 40):
        assert f"results/quick/figures/fig{k:02d}.png" in plan
