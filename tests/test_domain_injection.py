"""Shell boundaries, the L1 injector and the mass accounting of the binary scene (SPEC §1, §10)."""
import csv

import numpy as np
import pytest

from lmcb.engine.binary import Binary
from lmcb.engine.domain import Accounting, ShellBoundary
from lmcb.engine.injection import L1Injector, ballistic_stream_rate, full_opening, native_sites
from lmcb.engine.particles import Particles
from lmcb.engine.run import run_scene
from lmcb.engine.scheme import Physics
from lmcb.engine.simulation import Simulation
from lmcb.engine.snapshots import list_snapshots, read_snapshot

from conftest import SCENES

BINARY = Binary(0.5, 0.5, 1.0)
PHYSICS = Physics(dissipation="none", binary=(0.5, 0.5, 1.0))


def _sim(positions, velocities=None, effects=()):
    positions = np.asarray(positions, float)
    n = positions.shape[0]
    p = Particles(max(n, 1), effects=PHYSICS.effects())
    if n:
        p.add(positions, np.zeros((n, 3)) if velocities is None else velocities, 1e-9, 1e-3, 1e-12, 1e-3)
    return Simulation(PHYSICS, p, effects=effects, dt_empty=1e-3)


def test_removal_across_both_boundaries_in_one_step():
    acc = Accounting()
    shell = ShellBoundary(0.01, 1.0, BINARY, acc)
    pos = [[0.005, 0, 0],      # inside R_in: accreted
           [0.3, 0.0, 0.0],    # stays
           [1.2, 0.0, 0.0],    # beyond R_out: lost
           [0.2, 0.1, 0.0],    # stays
           [1.0, 0.005, 0.0],  # within R_in of the secondary: lost
           [0.0, -0.004, 0.0]]  # accreted
    sim = _sim(pos)
    ids_before = list(sim.p.ids[: sim.p.n])
    removed = shell.apply(sim)
    assert removed == 4
    assert acc.accreted.count == 2 and acc.lost.count == 2
    assert sim.p.n == 2
    assert sorted(np.round(np.linalg.norm(sim.p.pos[:2], axis=1), 6)) == sorted([0.3, round(np.hypot(0.2, 0.1), 6)])
    assert acc.accreted.mass == pytest.approx(2e-9) and acc.lost.mass == pytest.approx(2e-9)
    # The survivors keep their ids, in their previous relative order.
    survivors = list(sim.p.ids[:2])
    assert set(survivors) < set(ids_before)
    assert sorted(survivors, key=ids_before.index) == survivors


def test_injector_fills_only_free_sites_and_a_blocked_site_stays_empty():
    acc = Accounting()
    inj = L1Injector(BINARY, 5e-3, 0.25, 1e-15, 3e-3, 5e-3, 1.0, 0.03, 3, acc)
    sites = inj.sites
    assert len(sites) > 20 and np.all(sites[:, 0] < BINARY.l1)
    # Block one site with a particle closer than delta.
    blocked = sites[7] + np.array([0.0, 0.002, 0.0])
    sim = _sim([blocked], effects=[inj])
    created = inj.apply(sim)
    blocked_sites = np.linalg.norm(sites - blocked, axis=1) < 5e-3
    assert 1 <= blocked_sites.sum() < len(sites)
    assert created == len(sites) - blocked_sites.sum()
    d = np.linalg.norm(sim.p.pos[: sim.p.n, None, :] - sites[None, :, :], axis=2)
    assert np.sum(d[:, 7] < 1e-12) == 0  # nobody was created on the blocked site
    assert acc.injected.count == created
    # Nothing has moved: every site is now blocked, so a second call creates nothing.
    assert inj.apply(sim) == 0
    # Velocities point from the apex to the site, with the stream speed.
    new = sim.p.vel[1: sim.p.n]
    assert np.allclose(np.linalg.norm(new, axis=1), 0.25)
    rel = sim.p.pos[1: sim.p.n] - np.array([BINARY.l1, 0, 0])
    assert np.allclose(np.cross(new, rel), 0.0, atol=1e-14)
    # Ids are new and unique.
    assert len(set(sim.p.ids[: sim.p.n])) == sim.p.n


def test_native_sites_lie_in_the_cone():
    sites = native_sites(0.5, 5e-3, 1.0, 0.03, 3)
    s = 0.5 - sites[:, 0]
    lateral = np.hypot(sites[:, 1], sites[:, 2])
    assert np.all((s > 0) & (s <= 0.03 + 1e-12))
    assert np.all(lateral <= s * np.tan(0.5) + 1e-12)
    assert len(native_sites(0.5, 5e-3, 1.0, 0.03, 2)) < len(sites)
    with pytest.raises(ValueError, match="injection"):
        native_sites(0.5, 0.05, 1.0, 0.03, 3)


@pytest.mark.parametrize("measure, velocity", [("full", "radial"), ("half", "radial"), ("full", "axial")])
def test_each_stream_reading_injects_at_the_rate_its_geometry_sets(tmp_path, measure, velocity):
    """The calibration's stream readings (injection.opening_measure, injection.velocity) against the
    ballistic model of the cone (test particles in the Roche field, the free-site rule, steps drawn
    around the run's mean step): a short run at delta = h = 0.01, rate counted over t = 0.2-1.

    Measured: SPH/model 0.970 (full radial), 0.936 (half radial), 0.969 (full axial): the run is a few
    per cent lower because the stream's own pressure pushes new particles towards neighbouring sites,
    which the model leaves out; 8 % bounds it. The half-angle cone injects 4.7x the full one's rate here.
    """
    res = run_scene(SCENES / "lmcb.yaml", tmp_path, overrides=[
        ("injection.opening_measure", measure), ("injection.velocity", velocity), ("injection.delta", 0.01),
        ("injection.h", 0.01), ("time.t_end", 1.0), ("output.dt_snapshot", 1.0), ("output.dt_rates", 0.05)])
    assert res["status"] == "completed"
    rows = [r for r in csv.DictReader((tmp_path / "rates.csv").open()) if float(r["time"]) >= 0.2]
    t = np.array([float(r["time"]) for r in rows])
    rate = np.polyfit(t, [int(r["injected"]) for r in rows], 1)[0]
    sites = native_sites(BINARY.l1, 0.01, full_opening(1.0, measure), 0.03, 3)
    rel = sites - [BINARY.l1, 0.0, 0.0]
    directions = rel / np.linalg.norm(rel, axis=1)[:, None] if velocity == "radial" else np.tile([-1.0, 0, 0], (len(sites), 1))
    model = ballistic_stream_rate(sites, directions, 0.25227, 0.01, 1.0 / res["steps"], 1.5, binary=BINARY)
    assert rate == pytest.approx(model, rel=0.08)
    assert rate > (1000 if measure == "half" else 150)  # 1029 and ~220 measured: the half cone's wider base


def _stream_rate(tmp_path, placement, dt_rates):
    """Injected particles per unit time over t = 0.2-1 of the bare stream (delta = h = 0.01)."""
    out = tmp_path / f"{placement}-{dt_rates}"
    res = run_scene(SCENES / "lmcb.yaml", out, overrides=[
        ("injection.delta", 0.01), ("injection.h", 0.01), ("injection.placement", placement), ("time.t_end", 1.0),
        ("output.dt_snapshot", 1.0), ("output.dt_rates", dt_rates)])
    assert res["status"] == "completed"
    rows = [r for r in csv.DictReader((out / "rates.csv").open()) if float(r["time"]) >= 0.2]
    return np.polyfit([float(r["time"]) for r in rows], [int(r["injected"]) for r in rows], 1)[0]


def test_continuous_placement_keeps_the_stream_rate_whatever_the_step(tmp_path):
    """The free-site rule checked at a coarse cadence thins the stream: a site freed between two
    checks waits for the next. Steps held below 0.02 delta / v_inj by output.dt_rates give the rule's
    limit (1090 per unit time measured; the ballistic model 1088-1094); the run's own steps (mean
    5e-4, the longest ~0.01) give 1029 with `site` placement (-6 %) and 1107 with `continuous`
    (+1.3 %), whose sub-checks replay the rule within each step. Bounds: 4 % and 2.5 %."""
    fine = _stream_rate(tmp_path, "continuous", 0.0008)
    assert _stream_rate(tmp_path, "continuous", 0.05) == pytest.approx(fine, rel=0.025)
    assert _stream_rate(tmp_path, "site", 0.05) < 0.96 * fine


def test_half_angle_reading_is_refused_beyond_a_right_angle(tmp_path):
    from lmcb.engine.scene import SceneError, load_scene

    with pytest.raises(SceneError, match="injection.opening_rad.*pi/2"):
        load_scene(SCENES / "lmcb.yaml", [("injection.opening_measure", "half"), ("injection.opening_rad", 1.6)])
    with pytest.raises(SceneError, match="opening_measure"):
        load_scene(SCENES / "lmcb.yaml", [("injection.opening_measure", "quarter")])
    assert full_opening(1.0, "half") == 2.0 and full_opening(1.0, "full") == 1.0


def test_stream_off_injects_nothing_and_the_books_balance(tmp_path):
    """A gas blob near the primary, stream switched off: particles are only accreted or lost."""
    res = run_scene(SCENES / "lmcb.yaml", tmp_path, overrides=[
        ("injection.enabled", False), ("initial_conditions",
                                       {"type": "blob", "n": 300, "radius": 0.03, "centre": [0.15, 0.0, 0.0],
                                        "v_bulk": [0.0, 0.0, 0.0], "omega": [0.0, 0.0, 0.0], "eint": 1e-3,
                                        "mass": 1e-12, "h_factor": 1.2}),
        ("time.t_end", 0.3), ("output.dt_snapshot", 0.1), ("output.dt_rates", 0.05)])
    assert res["status"] == "completed"
    a = res["accounting"]
    assert a["injected"]["count"] == 0
    assert a["accreted"]["count"] > 0  # the blob falls onto the primary
    for row in csv.DictReader((tmp_path / "rates.csv").open()):
        assert int(row["injected"]) == 0
        assert 300 == int(row["n_domain"]) + int(row["accreted"]) + int(row["lost"])


def test_smoke_binary_run_forms_a_keplerian_disc(tmp_path):
    """Smoke resolution (delta = h = 0.01) to t = 10: the stream falls, circularises, and the disc's
    mean specific angular momentum is positive and within 30 % of Keplerian at its mean radius.

    Also: the accounting invariant (injected = in domain + accreted + lost) at every rate row.
    Measured here: about 20 s, 1368 particles at t = 10 (2305 injected, 824 accreted, 113 lost),
    j / j_K = 0.83.
    """
    from lmcb.analysis.disc import kepler_check

    res = run_scene(SCENES / "lmcb.yaml", tmp_path, overrides=[
        ("injection.delta", 0.01), ("injection.h", 0.01), ("time.t_end", 10.0), ("output.dt_snapshot", 2.0),
        ("injection.opening_measure", "full")])  # SPEC's narrower stream, at which the numbers above were measured
    assert res["status"] == "completed"
    rows = list(csv.DictReader((tmp_path / "rates.csv").open()))
    assert len(rows) == 101
    for row in rows:
        assert int(row["injected"]) == int(row["n_domain"]) + int(row["accreted"]) + int(row["lost"])
    a = res["accounting"]
    last = read_snapshot(list_snapshots(tmp_path)[-1])
    f = last["fields"]
    assert a["injected"]["mass"] == pytest.approx(f["Masses"].sum() + a["accreted"]["mass"] + a["lost"]["mass"],
                                                  rel=1e-12)
    assert last["header"]["Time"] == pytest.approx(10.0)
    assert int(rows[-1]["accreted"]) > 0  # the stream reached the primary
    disc = kepler_check(f["Coordinates"], f["Velocities"], BINARY)
    assert disc["n_disc"] > 0.5 * f["Masses"].size
    assert disc["j_mean"] > 0
    assert disc["ratio"] == pytest.approx(1.0, abs=0.3)
    assert res["health"]["min_internal_energy"] > 0
    # The energy budget (in domain + removed - injected) closes to 2.7 % here (measured; 0.98 % with
    # C_cfl = C_f = 0.1: first order in dt, cause still open, docs/physics.md). 5 % bounds it.
    assert res["health"]["energy_error"] < 0.05
