"""The stream calibration: its file, the readings' scenes and the table against the paper's numbers."""
import math
import subprocess
import sys

import numpy as np
import pytest
import xarray as xr

from lmcb.analysis import calibration as table
from lmcb.engine import scene as scene_mod
from lmcb.study import calibration
from lmcb.study.grid import Grid

from conftest import GRID_FILE, ROOT

SPEC_FILE = ROOT / "experiments" / "calibration.yaml"


@pytest.fixture(scope="module")
def spec():
    return calibration.load(SPEC_FILE)


def test_every_reading_runs_every_case_at_the_papers_resolution(spec):
    grid = Grid.load(GRID_FILE)
    assert {r for r, _ in calibration.runs(spec)} >= {"spec", "half_angle"}
    for reading, case in calibration.runs(spec):
        scene = calibration.reading_scene(grid, spec, reading, case)
        assert scene["injection"]["delta"] == 5e-3 and scene["name"] == case
        for key, value in spec["readings"][reading]["scene"].items():
            section, name = key.split(".")
            assert scene[section][name] == value
        assert scene["time"]["block_levels"] == 3
        stop = spec["readings"][reading].get("stop", {}).get(case)
        assert scene["time"]["t_end"] == (stop["t_end"] if stop else 100.0)
    half = calibration.reading_scene(grid, spec, "half_angle", "cubic-const-av-g1.1-inviscid")
    full = calibration.reading_scene(grid, spec, "spec", "cubic-const-av-g1.1-inviscid")
    assert (half["injection"]["opening_measure"], full["injection"]["opening_measure"]) == ("half", "full")
    with pytest.raises(calibration.CalibrationError, match="reading 'quarter' does not exist; allowed: spec"):
        calibration.reading_scene(grid, spec, "quarter", "cubic-const-av-g1.1-inviscid")


@pytest.mark.parametrize("edit, words", [
    (("metric: nn_median", "metric: nn_mean"), "metric 'nn_mean' is not one of"),
    (("    case: cubic-asph-av-g1.1-inviscid\n    range: [6000", "    case: erf-const-av-g1.1-inviscid\n    range: [6000"),
     "case 'erf-const-av-g1.1-inviscid' is not in cases"),
    (("    range: [12, 15]", "    range: [12]"), "targets.0.range"),
    (("readings:", "reading:"), "'reading' was unexpected"),
    (("    stop:\n      cubic-const-av-g1.1-inviscid:", "    stop:\n      erf-const-av-g1.1-inviscid:"),
     r"readings.half_angle.stop: case 'erf-const-av-g1.1-inviscid' is not one the reading runs"),
    (("        t_end: 40\n", ""), "readings.half_angle.stop.cubic-const-av-g1.1-inviscid: 't_end' is a required"),
])
def test_a_bad_calibration_file_is_refused_naming_the_key(tmp_path, edit, words):
    bad = tmp_path / "calibration.yaml"
    text = SPEC_FILE.read_text()
    assert edit[0] in text
    bad.write_text(text.replace(edit[0], edit[1], 1))
    with pytest.raises(calibration.CalibrationError, match=words):
        calibration.load(bad)
    with pytest.raises(calibration.CalibrationError, match="does not exist"):
        calibration.load(tmp_path / "none.yaml")


def _dataset(path, case, nn, n_total, disc_n, radius, s_fit=0.15, kepler=0.05, rates=(100.0, 60.0, 5.0)):
    """A reduced run with the diagnostics the targets read (analysis.reduce's names) and rate rows."""
    t = np.arange(0.0, 11.0)
    rt = np.linspace(0.0, 10.0, 101)
    inj, acc, lost = (r * rt for r in rates)
    values = {"n_total": n_total, "disc_n": disc_n, "disc_radius": radius, "disc_thickness": 0.2,
              "torus_peak": 0.1, "kepler_deviation": kepler, "s_fit": s_fit, "nn_median": nn}
    ds = xr.Dataset({k: ("time", np.full(t.size, v, float)) for k, v in values.items()}, coords={"time": t})
    ds["injected"], ds["accreted"], ds["lost"] = (("rate_time", x) for x in (inj, acc, lost))
    ds["n_domain"] = ("rate_time", inj - acc - lost)
    ds = ds.assign_coords(rate_time=rt)
    ds.attrs.update(case_id=case, status="completed", t_reached=10.0)
    ds.to_netcdf(path)
    return path


def test_the_table_puts_each_reading_beside_the_papers_numbers_and_names_the_closest(spec, tmp_path):
    const, asph = "cubic-const-av-g1.1-inviscid", "cubic-asph-av-g1.1-inviscid"
    paths = {
        # the SPEC stream: a sparse disc (5 neighbours), ASPH keeping 40 % of it
        ("spec", const): _dataset(tmp_path / "a.nc", const, nn=5, n_total=35000, disc_n=34000, radius=0.33),
        ("spec", asph): _dataset(tmp_path / "b.nc", asph, nn=40, n_total=14000, disc_n=13600, radius=0.3),
        # a reading meeting every target
        ("half_angle", const): _dataset(tmp_path / "c.nc", const, nn=13, n_total=90000, disc_n=88000, radius=0.3),
        ("half_angle", asph): _dataset(tmp_path / "d.nc", asph, nn=40, n_total=6500, disc_n=1000, radius=0.4),
    }
    rows, summary = table.write(spec, paths, tmp_path / "out")
    s = summary.set_index("reading")
    assert s.loc["half_angle", "targets_met"] == len(spec["targets"]) and s.loc["half_angle", "distance"] == 0
    assert s.loc["spec", "targets_met"] == len(spec["targets"]) - 3  # nn, ASPH N and C1's ratio miss
    assert s.loc["spec", "stream_per_t"] == pytest.approx(100.0)
    assert table.closest(summary, rows) == "half_angle"
    assert "cubic-asph-av-g1.1-inviscid at t = 8: at t = 7 the disc holds" in s.loc["half_angle", "stopped"]
    assert s.loc["spec", "stopped"].startswith("cubic-asph-av-g1.1-inviscid at t = 50: ")
    nn = rows[(rows.reading == "spec") & (rows.metric == "nn_median")].iloc[0]
    assert nn["value"] == 5 and nn["meets"] == "no" and nn["distance"] == pytest.approx((12 - 5) / 3)
    ratio = rows[(rows.reading == "spec") & (rows.metric == "disc_n_ratio")].iloc[0]
    assert ratio["value"] == pytest.approx(13600 / 34000) and ratio["case"] == f"{asph} / {const}"
    md = (tmp_path / "out" / "calibration.md").read_text()
    assert "**half_angle**" in md and "12 - 15" in md
    # a run not given is 'no run', and counts as infinitely far
    del paths[("half_angle", asph)]
    rows, summary = table.table(spec, paths)
    assert set(rows[(rows.reading == "half_angle") & (rows.case.str.startswith(asph))]["meets"]) == {"no run"}
    s = summary.set_index("reading")
    assert s.loc["half_angle", "targets_met"] == len(spec["targets"]) - 2 and s.loc["half_angle", "distance"] == math.inf
    assert table.closest(summary) == "spec"  # over every target, a missing run is infinitely far
    assert table.closest(summary, rows) == "half_angle"  # over the targets both readings measured


def test_closest_weighs_how_far_a_target_is_missed(spec, tmp_path):
    """Meeting more targets by a hair does not beat missing one by a factor of three."""
    const, asph = "cubic-const-av-g1.1-inviscid", "cubic-asph-av-g1.1-inviscid"
    paths = {("spec", const): _dataset(tmp_path / "a.nc", const, nn=5, n_total=35000, disc_n=34000, radius=0.33),
             ("half_angle", const): _dataset(tmp_path / "b.nc", const, nn=11, n_total=1e5, disc_n=1e5, radius=0.36,
                                             s_fit=0.09)}
    rows, summary = table.table(spec, paths)
    s = summary.set_index("reading")
    assert s.loc["spec", "targets_met"] > s.loc["half_angle", "targets_met"]
    assert table.closest(summary, rows) == "half_angle"


def test_rates_ordered_reads_the_last_third(tmp_path):
    ok = xr.open_dataset(_dataset(tmp_path / "ok.nc", "c", 1, 1, 1, 1, rates=(100.0, 60.0, 5.0)))
    bad = xr.open_dataset(_dataset(tmp_path / "bad.nc", "c", 1, 1, 1, 1, rates=(100.0, 5.0, 60.0)))
    assert table.METRICS["rates_ordered"](ok) == 1.0 and table.METRICS["rates_ordered"](bad) == 0.0
    assert table.distance(0.0, 1, 1) == 1.0 and table.distance(1.0, 1, 1) == 0.0
    assert table.distance(math.nan, 0, 1) == math.inf


def test_cli_scene_and_a_bad_dataset_argument():
    run = lambda *a: subprocess.run([sys.executable, "-m", "lmcb.cli", "calibration", *a], capture_output=True, text=True)
    res = run("scene", "half_angle", "cubic-const-av-g1.1-inviscid")
    assert res.returncode == 0 and "opening_measure: half" in res.stdout
    res = run("table", "--dataset", "half_angle:cubic=x.nc", "--out", "/tmp/never")
    assert res.returncode == 2 and "expected READING/CASE=PATH" in res.stderr
    res = run("runs")
    assert res.returncode == 0 and "half_angle cubic-const-av-g1.1-inviscid" in res.stdout


def test_disc_n_ratio_compares_two_runs_at_the_last_time_both_reached():
    """A run stopped at t = 4 is compared with the other's disc at t = 4, not at its t = 10."""
    grows = xr.Dataset({"disc_n": ("time", 1000.0 * np.arange(11.0))}, coords={"time": np.arange(11.0)})
    stopped = xr.Dataset({"disc_n": ("time", 500.0 * np.arange(5.0))}, coords={"time": np.arange(5.0)})
    target = {"metric": "disc_n_ratio", "case": "a", "versus": "b"}
    assert table.measure(target, {"a": stopped, "b": grows}) == pytest.approx(0.5)
    assert table.measure(target, {"a": grows, "b": stopped}) == pytest.approx(2.0)
    assert math.isnan(table.measure(target, {"a": grows}))


def test_the_damped_eos_study_runs_each_reading_of_n_beside_its_av_partner():
    """experiments/calibration_eos_damping.yaml: a second study, named by its file (its results and
    records go to <name>/), each reading of B.41's n a scene of the damped case at the quick profile."""
    path = ROOT / "experiments" / "calibration_eos_damping.yaml"
    assert calibration.study_name(path) == "calibration_eos_damping" and calibration.study_name(SPEC_FILE) == "calibration"
    study, grid = calibration.load(path), Grid.load(GRID_FILE)
    damped = "cubic-const-eos_damping-g1.1-inviscid"
    scenes = {r: calibration.reading_scene(grid, study, r, damped) for r in study["readings"]}
    assert {r: (s["physics"]["eos_damping"]["number_density"], s["physics"]["eos_damping"]["k"]) for r, s in scenes.items()} \
        == {"particles": ("particles", 2e3), "molecules": ("molecules", 2e3), "particles_k1e-5": ("particles", 1e-5)}
    # SPEC's reading is the grid's case as the quick profile ran it when the study's records were
    # made (the study pins that integration: L = 3, C_orb = C_f, site placement, C_cfl = 0.3).
    quick = grid.scene(damped, "quick")
    for key, value in {"time.block_levels": 3, "time.c_orbit": None, "injection.placement": "site",
                       "time.c_cfl": 0.3}.items():
        scene_mod.set_key(quick, key, value)
    assert {k: v for k, v in scenes["particles"].items() if k != "description"} == \
        {k: v for k, v in scene_mod.validate(quick).items() if k != "description"}


def test_radius_ratio_and_torus_peak_range():
    """C4's two measures as calibration metrics: radius over the partner's at the last time both
    reached; the torus peak's (max - min) / median over the last third (t >= 2/3 t_end), the peak
    read from the radial profile inside r_xy < 0.4, where the stream's denser bins at L1 do not count."""
    from lmcb.analysis.reduce import R_EDGES

    t = np.arange(10.0)
    r = 0.5 * (R_EDGES[1:] + R_EDGES[:-1])
    peaks = [0.295] * 6 + [0.105, 0.115, 0.105, 0.125]
    rho = np.array([1.0 + np.exp(-((r - p) / 0.01) ** 2) + 5.0 * (np.abs(r - 0.485) < 0.006) for p in peaks])
    small = xr.Dataset({"disc_radius": ("time", np.full(10, 0.2)), "radial_rho_mean": (("time", "r_bin"), rho),
                        "radial_count": (("time", "r_bin"), np.full(rho.shape, 10.0))}, coords={"time": t, "r_bin": r})
    big = xr.Dataset({"disc_radius": ("time", np.full(10, 0.4))}, coords={"time": t})
    assert table.measure({"metric": "radius_ratio", "case": "a", "versus": "b"}, {"a": small, "b": big}) == 0.5
    # the last third is t >= 6: peaks 0.105, 0.115, 0.105, 0.125 -> (0.125 - 0.105) / 0.11
    assert table.measure({"metric": "torus_peak_range", "case": "a"}, {"a": small}) == pytest.approx(0.02 / 0.11)


def test_a_study_reads_each_runs_energy_budget_from_its_record(tmp_path):
    """experiments/calibration_numerics.yaml: the quick selection under two integrations, judged by C1's
    ratio and by each run's energy budget, which the table reads from the record.json beside the
    reduced dataset (health.energy_error); a run without one is 'no run' for that target. Its
    `closed` reading is the quick profile as it runs today, so its runs are the quick records."""
    import json

    study = calibration.load(ROOT / "experiments" / "calibration_numerics.yaml")
    grid = Grid.load(GRID_FILE)
    assert set(study["cases"]) <= set(grid.cases("quick"))  # the selection the former integration ran
    for case in study["cases"]:
        closed = calibration.reading_scene(grid, study, "closed", case)
        quick = grid.scene(case, "quick")
        assert {k: v for k, v in closed.items() if k != "description"} == \
            {k: v for k, v in quick.items() if k != "description"}
    c1 = ["cubic-asph-av-g1.1-inviscid", "cubic-const-av-g1.1-inviscid", "wendland_c2-asph-av-g1.1-inviscid",
          "wendland_c2-const-av-g1.1-inviscid"]
    study = {**study, "cases": c1, "targets": [t for t in study["targets"] if t["case"] in c1]}
    assert len(study["targets"]) == 6  # C1's two ratios, four budgets
    paths = {}
    for reading, error in (("recorded", 0.3), ("closed", 0.004)):
        for case in c1:
            run = tmp_path / reading / case
            run.mkdir(parents=True)
            asph = "-asph-" in case
            paths[(reading, case)] = _dataset(run / "profiles.nc", case, nn=40 if asph else 8, n_total=5000,
                                              disc_n=3000 if asph else 4000, radius=0.35)
            if not (reading == "closed" and case.startswith("wendland_c2-asph")):
                (run / "record.json").write_text(json.dumps({"health": {"energy_error": error if asph else 0.01}}))
    rows, summary = table.table(study, paths)
    budget = rows[rows.metric == "energy_error"].set_index(["reading", "case"])
    assert budget.loc[("recorded", "cubic-asph-av-g1.1-inviscid"), "value"] == 0.3
    assert budget.loc[("recorded", "cubic-asph-av-g1.1-inviscid"), "meets"] == "no"
    assert budget.loc[("closed", "cubic-asph-av-g1.1-inviscid"), "meets"] == "yes"
    assert budget.loc[("closed", "wendland_c2-asph-av-g1.1-inviscid"), "meets"] == "no run"
    assert budget.loc[("closed", "cubic-const-av-g1.1-inviscid"), "meets"] == "yes"
    ratios = rows[rows.metric == "disc_n_ratio"]
    assert set(ratios["value"]) == {0.75} and set(ratios["meets"]) == {"no"}
    s = summary.set_index("reading")
    assert s.loc["recorded", "targets_met"] == 2 and s.loc["closed", "targets_met"] == 3
    runs = table.run_table(study, paths).set_index("case")
    assert list(runs.index) == c1
    assert runs.loc["cubic-asph-av-g1.1-inviscid", "recorded: energy error"] == 0.3
    assert runs.loc["cubic-asph-av-g1.1-inviscid", "closed: energy error"] == 0.004
    assert math.isnan(runs.loc["wendland_c2-asph-av-g1.1-inviscid", "closed: energy error"])
    assert runs.loc["wendland_c2-asph-av-g1.1-inviscid", "closed: disc N"] == 3000
    assert runs.loc["cubic-const-av-g1.1-inviscid", "recorded: t"] == 10.0
