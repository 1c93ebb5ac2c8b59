"""Profile reduction (SPEC §8) on synthetic binary snapshots with known answers, and the
figure, table and comparison steps that read its datasets."""
import json
import math

import numpy as np
import pytest
import xarray as xr

from lmcb.analysis import compare, figures, tables
from lmcb.analysis.reduce import (ReductionError, binary_of_config, combine, disc_diagnostics, emission_lines,
                                  reduce_run, write_dataset)
from lmcb.study.grid import Grid
from lmcb.engine.snapshots import snapshot_path, write_snapshot

from conftest import EXPERIMENTS, GRID_FILE

UNITS = {"length_cm": 1e11, "mass_g": 3.978e33, "time_s": 1941.0}
OMEGA = 1.0
M1 = 0.5


def keplerian_ring(n, radius, thickness, s, rng, eps_power=-1.5):
    """A thin ring about the primary: r_xy = radius, |z|/r <= thickness (uniform), Keplerian
    inertial velocities (stored in the rotating frame), eps = s r^-3/2."""
    phi = rng.uniform(0, 2 * np.pi, n)
    r = radius * (1 + 0.01 * rng.uniform(-1, 1, n))
    z = thickness * r * rng.uniform(-1, 1, n)
    pos = np.column_stack([r * np.cos(phi), r * np.sin(phi), z])
    vk = np.sqrt(M1 / r)
    v_in = np.column_stack([-vk * np.sin(phi), vk * np.cos(phi), np.zeros(n)])
    vel = v_in.copy()
    vel[:, 0] += OMEGA * pos[:, 1]  # rotating frame: v_rot = v_in - Omega x r
    vel[:, 1] -= OMEGA * pos[:, 0]
    eint = s * r ** eps_power
    rho = 1.0 + np.exp(-(((r - radius) / (0.004 * radius)) ** 2))  # densest at the ring's radius
    return pos, vel, eint, rho


def write_run(run_dir, snaps, case="cubic-const-av-g1.1-inviscid", status="completed", profile="smoke", neighbours=20,
              budget=None):
    """A run directory as `lmcb run` leaves it: record.json, rates.csv, snapshots and, given ``budget``
    (the budget error's growth per unit time), energy.csv."""
    config = Grid.load(GRID_FILE).scene(case, profile)
    run_dir.mkdir(parents=True, exist_ok=True)
    for k, (t, pos, vel, eint, rho) in enumerate(snaps):
        n = len(pos)
        fields = {"ParticleIDs": np.arange(n), "Coordinates": pos, "Velocities": vel, "Masses": np.full(n, 1e-9),
                  "Density": rho, "InternalEnergy": eint, "SmoothingLength": np.full(n, 0.01),
                  "Pressure": np.full(n, 0.1), "NeighbourCount": np.full(n, neighbours, np.int32)}
        write_snapshot(snapshot_path(run_dir, k), fields, time=t, step=k, dimension=3, case_id=case,
                       code_version="test", config_yaml="name: x\n", units=UNITS)
    times = np.linspace(0, snaps[-1][0], 11)
    rows = ["time,n_domain,injected,accreted,lost"]
    rows += [f"{t},{int(10 * t)},{int(30 * t)},{int(12 * t)},{int(8 * t)}" for t in times]
    (run_dir / "rates.csv").write_text("\n".join(rows) + "\n")
    if budget is not None:
        from lmcb.engine.run import ENERGY_COLUMNS

        rows = [",".join(ENERGY_COLUMNS)]
        rows += [f"{t},1,1,-3,0,0,0,{-1 - t},{budget * t},0,{int(1000 * t)}" for t in times]
        (run_dir / "energy.csv").write_text("\n".join(rows) + "\n")
    record = {"case_id": case, "config": config, "status": status, "error": None if status == "completed" else "x",
              "t_end": config["time"]["t_end"], "t_reached": snaps[-1][0], "steps": 100, "particle_steps": 10_000,
              "wall_s": 2.0, "cpu_s": 2.0, "compile_s": 1.0, "code_version": "test", "units": UNITS,
              "health": {"nonfinite_events": 0, "min_density": 1.0, "min_internal_energy": 0.1,
                         "energy_error": 0.01, "momentum_error": None}}
    (run_dir / "record.json").write_text(json.dumps(record))
    return config


@pytest.fixture
def rng():
    return np.random.default_rng(1)


def test_disc_diagnostics_of_a_thin_keplerian_ring(rng):
    """Known answers: radius 0.2 (95th percentile of r_xy within 1 %), thickness: the 90th
    percentile of a uniform |z|/r on [0, 0.05] is 0.045, S = 0.15, Keplerian deviation 0."""
    pos, vel, eint, rho = keplerian_ring(4000, 0.2, 0.05, 0.15, rng)
    binary = binary_of_config({"binary": {"m1_msun": 1, "m2_msun": 1}})
    d = disc_diagnostics(pos, vel, rho, eint, np.full(4000, 20), np.full(4000, 1e-9), binary)
    assert d["disc_n"] == 4000
    assert d["disc_radius"] == pytest.approx(0.2, rel=0.011)
    assert d["disc_thickness"] == pytest.approx(0.045, rel=0.05)  # sampling error of 4000 points ~1 %
    assert d["s_fit"] == pytest.approx(0.15, rel=1e-12)
    assert math.isnan(d["kepler_deviation"])  # C9 looks inside r_xy < 0.15 only: empty here
    assert d["torus_peak"] in (pytest.approx(0.195), pytest.approx(0.205))  # a bin next to r = 0.2 (bins of 0.01)
    assert d["nn_median"] == 20
    pos, vel, eint, _ = keplerian_ring(500, 0.1, 0.05, 0.15, rng)
    d = disc_diagnostics(pos, vel, np.ones(500), eint, np.ones(500), np.ones(500), binary)
    assert d["kepler_deviation"] == pytest.approx(0.0, abs=1e-12)
    vel *= 0.0  # at rest in the rotating frame: inertial speed Omega r against v_K = sqrt(M1 / r)
    d = disc_diagnostics(pos, vel, np.ones(500), eint, np.ones(500), np.ones(500), binary)
    assert d["kepler_deviation"] == pytest.approx(1 - 0.1 / math.sqrt(M1 / 0.1), rel=0.02)


def test_particles_outside_the_roche_lobe_are_not_disc(rng):
    pos, vel, eint, _ = keplerian_ring(100, 0.2, 0.05, 0.15, rng)
    pos[:10, :] = (0.8, 0.0, 0.0)  # beyond L1 (x_L1 = 0.5), inside the donor's lobe
    binary = binary_of_config({"binary": {"m1_msun": 1, "m2_msun": 1}})
    d = disc_diagnostics(pos, vel, np.ones(100), eint, np.ones(100), np.ones(100), binary)
    assert d["disc_n"] == 90 and d["n_total"] == 100


def test_emission_line_of_a_ring_is_double_horned_edge_on_and_single_face_on(rng):
    pos, vel, eint, _ = keplerian_ring(3000, 0.2, 0.01, 1e-6, rng)
    lines = emission_lines(pos, vel, np.ones(3000), eint, np.ones(3000), 1.1, 1.0, OMEGA)
    v = np.linspace(-4, 4, 161)
    v = 0.5 * (v[1:] + v[:-1])
    assert lines[0].max() == pytest.approx(1.0)  # normalised to the -z view
    assert abs(v[np.argmax(lines[0])]) < 0.1     # face on: no line-of-sight motion
    edge = lines[1]                              # +x view: horns at +-v_K = +-sqrt(0.5/0.2) = 1.58
    horn = abs(v[np.argmax(edge)])
    assert horn == pytest.approx(math.sqrt(M1 / 0.2), abs=0.1)
    assert edge[np.argmin(abs(v))] < 0.5 * edge.max()  # a dip at line centre


def test_reduce_run_dataset_and_torus_drift(tmp_path, rng):
    """A torus whose radius moves from 0.15 to 0.25 shows that drift in torus_peak."""
    snaps = []
    for k, radius in enumerate((0.15, 0.2, 0.25)):
        snaps.append((float(k), *keplerian_ring(2000, radius, 0.05, 0.15, rng)))
    run = tmp_path / "smoke" / "cubic-const-av-g1.1-inviscid"
    write_run(run, snaps)
    ds = reduce_run(run, profile="smoke")
    assert list(ds.time.values) == [0.0, 1.0, 2.0]
    assert ds.torus_peak.values == pytest.approx([0.15, 0.2, 0.25], abs=0.0051)  # within half a bin
    assert ds.disc_radius.values == pytest.approx([0.15, 0.2, 0.25], rel=0.011)
    assert ds.radial_count.sum(dim="r_bin").values.tolist() == [2000, 2000, 2000]
    assert ds.sizes["particle"] == 2000 and ds.attrs["scatter_time"] == 2.0
    # rates: 30 injected per unit time in the synthetic rates.csv
    assert np.nanmean(ds.injected_rate.values) == pytest.approx(30, rel=0.1)
    assert "g cm-3" in ds.radial_rho_mean.attrs["units"]
    # CF: time in units of t0 (units "1", t0 in t0_s) and in seconds (time_s)
    assert ds.time.attrs["units"] == "1" and ds.time.attrs["t0_s"] == pytest.approx(1941)
    assert ds.time_s.attrs["units"] == "s" and ds.time_s.values == pytest.approx(ds.time.values * 1941)
    assert ds["view"].dtype.kind == "i" and list(ds["view_name"].values) == ["-z", "+x", "+y", "x+y"]
    assert all("long_name" in ds[v].attrs for v in [*ds.data_vars, *ds.coords])
    path = tmp_path / "profiles.nc"
    write_dataset(ds, path)
    with xr.open_dataset(path) as back:
        assert set(ds.data_vars) == set(back.data_vars)


def test_half_written_snapshot_is_skipped_not_used(tmp_path, rng, caplog):
    snaps = [(float(k), *keplerian_ring(500, 0.2, 0.05, 0.15, rng)) for k in range(3)]
    run = tmp_path / "r"
    write_run(run, snaps)
    last = snapshot_path(run, 2)
    last.write_bytes(last.read_bytes()[:2000])  # a job killed while the file was being copied
    (run / "snapshots" / "snap_00003.h5.tmp-123").write_bytes(b"partial")  # an unfinished atomic write
    ds = reduce_run(run)
    assert list(ds.time.values) == [0.0, 1.0]
    assert ds.attrs["skipped_snapshots"] == "snap_00002.h5"
    assert "skipped" in caplog.text


def test_run_without_record_or_snapshots_is_refused(tmp_path, rng):
    with pytest.raises(ReductionError, match="no record.json"):
        reduce_run(tmp_path)
    write_run(tmp_path / "r", [(0.0, *keplerian_ring(10, 0.2, 0.05, 0.15, rng))])
    for p in (tmp_path / "r" / "snapshots").iterdir():
        p.unlink()
    with pytest.raises(ReductionError, match="no complete snapshot"):
        reduce_run(tmp_path / "r")


@pytest.fixture
def two_cases(tmp_path, rng):
    paths = {}
    grid = Grid.load(GRID_FILE)
    for case, radius, budget in (("cubic-const-av-g1.1-inviscid", 0.2, 0.01), ("erf-const-av-g1.01-inviscid", 0.3, None)):
        run = tmp_path / "smoke" / case
        snaps = [(float(k), *keplerian_ring(800, radius, 0.05, 0.15, rng)) for k in range(2)]
        write_run(run, snaps, case=case, budget=budget)
        from lmcb.analysis.reduce import case_axes_coords
        ds = reduce_run(run, "smoke", case_axes_coords(grid.parse(case)))
        write_dataset(ds, run / "profiles.nc")
        paths[case] = run / "profiles.nc"
    return tmp_path, paths


def test_combined_dataset_selects_by_case_axes(two_cases):
    _, paths = two_cases
    ds = combine(paths.values())
    sub = ds.sel(kernel="erf", gamma=1.01)
    assert sub.disc_radius.values.ravel()[-1] == pytest.approx(0.3, rel=0.011)
    assert ds.sel(kernel="cubic").disc_radius.values.ravel()[-1] == pytest.approx(0.2, rel=0.011)


def test_every_figure_family_draws(two_cases, tmp_path):
    _, paths = two_cases
    datasets = {c: xr.open_dataset(p) for c, p in paths.items()}
    specs = figures.load_figure_specs(EXPERIMENTS / "figures.yaml")
    families = {}
    for fig_id, spec in specs.items():
        families.setdefault(spec["family"], fig_id)
    assert set(families) == set(figures.FAMILIES)
    for fam, fig_id in families.items():
        spec = dict(specs[fig_id], cases=list(paths) + ["cubic-asph-av-g1.1-inviscid"])  # one missing case
        out = tmp_path / f"{fig_id}.png"
        figures.draw_figure(fig_id, datasets, out, {fig_id: spec})
        assert out.stat().st_size > 10_000, fam
    with pytest.raises(figures.FigureError, match="fig99"):
        figures.draw_figure("fig99", datasets, tmp_path / "x.png", specs)


def test_figures_file_names_only_paper_cases():
    paper = set(Grid.load(GRID_FILE).cases("paper"))
    specs = figures.load_figure_specs(EXPERIMENTS / "figures.yaml")
    assert sorted(specs) == [f"fig{k:02d}" for k in range(1, 40)]
    for fig_id, spec in specs.items():
        assert set(spec["cases"]) <= paper, fig_id


def test_rates_table_mean_over_the_last_third(two_cases, tmp_path):
    _, paths = two_cases
    df = tables.write_rates_table(paths.values(), tmp_path / "tables")
    # synthetic cumulative counts int(30 t), int(12 t), int(8 t) sampled at t = 0, 0.1, ..., 1
    assert df["injected_per_t"].tolist() == pytest.approx([30, 30], rel=0.15)
    assert df["accreted_per_t"].tolist() == pytest.approx([12, 12], rel=0.3)
    assert (tmp_path / "tables" / "rates.md").read_text().count("|") > 10


def test_comparison_report_flags_differences(two_cases, tmp_path):
    root, paths = two_cases
    items = compare.resolve_items(list(paths), "smoke", results=root, db_url=None)
    html_page, md = compare.build_report(items, "kernels")
    diffs = compare.differences(compare.summary_table(items))
    radius = diffs[diffs.metric == "disc_radius"]
    assert len(radius) == 1 and radius.relative.iloc[0] == pytest.approx(0.5, rel=0.05)  # 0.3 vs 0.2
    assert "physics.kernel" in md and "data:image/png;base64," in html_page
    # the energy budget of the case that has energy.csv, the other named as lacking it
    figs = compare.overlay_figures(items)
    assert "Energy budget against time" in figs and "Energy budget against time" in html_page
    ds = xr.open_dataset(paths["cubic-const-av-g1.1-inviscid"])
    assert ds["budget_error"].values[-1] == pytest.approx(0.01) and "energy_time" not in xr.open_dataset(
        paths["erf-const-av-g1.01-inviscid"]).coords
    with pytest.raises(compare.CompareError, match="no run directory"):
        compare.resolve_items(["cubic-const-av-g1.1-inviscid", "nope"], "smoke", results=root)
