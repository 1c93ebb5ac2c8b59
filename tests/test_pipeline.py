"""The whole pipeline at the smoke profile, end to end (issue 6's CI check), and the plan of a
single-case rerun.

`snakemake reproduce_all --config profile=smoke results=<tmp>` runs every case of the paper
selection, reduces, ingests, draws every figure, writes the tables and the standard reports.
About 10 min on 2 cores from a cold numba cache: a third of it the 25 case runs (compiling their variants), the
rest 39 figure processes, reductions, reports and the stability suite."""
import json
import re
import shutil
import sqlite3
import subprocess
import sys
from pathlib import Path

import pytest
import xarray as xr

from conftest import EXPERIMENTS, GRID_FILE, ROOT, SESSION_OUTPUTS
from lmcb.study.grid import Grid

PROFILE = "smoke"
DATASET_VARIABLES = {"disc_n", "disc_radius", "disc_thickness", "torus_peak", "kepler_deviation", "s_fit",
                     "nn_median", "radial_rho_mean", "radial_eps_p50", "vertical_v_p90", "h_hist", "nn_hist",
                     "particle_x", "particle_rho", "emission_line", "injected_rate", "accreted"}


def snakemake(*args, timeout=3600):
    # The smoke pipeline takes ~20 min of a worker in CI and 25+ on a loaded machine: an hour bounds a hang only.
    exe = Path(sys.executable).with_name("snakemake")
    exe = str(exe) if exe.exists() else shutil.which("snakemake")
    env_path = f"{Path(sys.executable).parent}:{__import__('os').environ['PATH']}"  # the rules call `lmcb`
    return subprocess.run([exe, *args], cwd=ROOT, capture_output=True, text=True, timeout=timeout,
                          env={**__import__("os").environ, "PATH": env_path})


@pytest.fixture(scope="module")
def smoke_results(tmp_path_factory):
    results = tmp_path_factory.mktemp("results")
    res = snakemake("reproduce_all", "--cores", "2", "--config", f"profile={PROFILE}", f"results={results}")
    assert res.returncode == 0, (res.stdout + res.stderr)[-4000:]
    SESSION_OUTPUTS["smoke_results"] = results
    return results


def test_every_output_of_reproduce_all_exists(smoke_results):
    out = smoke_results / PROFILE
    grid = Grid.load(GRID_FILE)
    cases = grid.cases("paper")
    for fig in [f"fig{k:02d}" for k in range(1, 40)]:
        assert (out / "figures" / f"{fig}.png").stat().st_size > 5_000, fig
    for name in ("table_A1.csv", "table_A1.md", "figA40.png", "figA41.png"):
        assert (smoke_results / "kernels" / name).stat().st_size > 0
    assert (smoke_results / "verification" / "summary.md").stat().st_size > 0
    assert (out / "tables" / "rates.csv").stat().st_size > 0 and (out / "tables" / "rates.md").stat().st_size > 0
    for report in ("kernels-g1.1", "dissipation-werf-g1.1", "viscous-g1.1"):
        html = (out / "reports" / f"{report}.html").read_text()
        assert "data:image/png;base64," in html and (out / "reports" / f"{report}.md").is_file()
    # every per-case netCDF opens with xarray and has the documented variables
    for case in cases:
        with xr.open_dataset(out / case / "profiles.nc") as ds:
            missing = DATASET_VARIABLES - set(ds.data_vars)
            assert not missing, (case, missing)
            assert ds.attrs["case_id"] == case and ds["kernel"].item() == grid.parse(case).kernel
    with xr.open_dataset(out / "profiles.nc") as combined:
        assert combined.sizes["case"] == len(cases)


def test_database_holds_one_completed_run_per_case(smoke_results):
    con = sqlite3.connect(smoke_results / "lmcb.sqlite")
    rows = con.execute("SELECT case_id, status, COUNT(*) FROM runs WHERE profile = ? GROUP BY case_id",
                       (PROFILE,)).fetchall()
    con.close()
    by_case = {c: (s, n) for c, s, n in rows}
    assert sorted(by_case) == sorted(Grid.load(GRID_FILE).cases("paper"))
    for case, (status, n) in by_case.items():
        record = json.loads((smoke_results / PROFILE / case / "record.json").read_text())
        assert n == 1 and status == record["status"] == "completed", (case, record.get("error"))


def _planned_outputs(plan: str) -> set:
    return set(re.findall(r"^\s+output: (.+)$", plan, flags=re.M))


def test_rerunning_one_case_touches_only_what_depends_on_it(smoke_results):
    case = "cubic-const-av-g1.1-inviscid"
    record = smoke_results / PROFILE / case / "record.json"
    res = snakemake("-n", "reproduce_all", "--cores", "2", "--config", f"profile={PROFILE}",
                    f"results={smoke_results}", "--forcerun", str(record))
    assert res.returncode == 0, res.stderr[-3000:]
    outputs = {o for line in _planned_outputs(res.stdout + res.stderr) for o in line.split(", ")}
    shared = ("/figures/", "/reports/", "/tables/", "/claims/")
    case_outputs = {o for o in outputs if f"/{PROFILE}/" in o and not any(s in o for s in shared)
                    and not o.endswith(f"/{PROFILE}/profiles.nc")}
    assert case_outputs == {str(smoke_results / PROFILE / case / f) for f in
                            ("record.json", "profiles.nc", "ingested.json")}
    figures = {Path(o).stem for o in outputs if "/figures/" in o}
    from lmcb.analysis.figures import load_figure_specs
    expected = {f for f, spec in load_figure_specs(EXPERIMENTS / "figures.yaml").items() if case in spec["cases"]}
    assert figures == expected and expected  # figs 1, 5, 8-10, 34, 37 show this case
    assert not any("/kernels/" in o or "/verification/" in o for o in outputs)
    assert str(smoke_results / PROFILE / "claims" / "claims.md") in outputs  # the claims read every case


def test_unknown_profile_is_refused_before_anything_runs(smoke_results):
    res = snakemake("-n", "reproduce_all", "--cores", "1", "--config", "profile=huge", f"results={smoke_results}")
    assert res.returncode != 0 and "profile 'huge' does not exist; allowed: paper, quick, smoke" in res.stderr


def test_a_rerun_keeps_the_earlier_legs_in_history_log(smoke_results):
    """Snakemake empties a job's log (run.log) before rerunning it; history.log keeps every leg.
    Last in this module: it rewrites one case's record.json (the other tests read it first)."""
    case_dir = smoke_results / PROFILE / "cubic-const-av-g1.1-inviscid"
    first = (case_dir / "run.log").read_text()
    assert "completed" in first and (case_dir / "history.log").read_text().count("=== ") == 1
    record = case_dir / "record.json"
    res = snakemake(str(record), "--forcerun", str(record), "--cores", "1", "--config", f"profile={PROFILE}",
                    f"results={smoke_results}")
    assert res.returncode == 0, res.stderr[-3000:]
    history = (case_dir / "history.log").read_text()
    legs = history.split("=== ")[1:]
    assert len(legs) == 2 and all("lmcb run" in leg and "completed" in leg for leg in legs)
    assert (case_dir / "run.log").read_text().count("completed in") == 1
