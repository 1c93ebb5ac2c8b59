"""The accuracy-cost study (SPEC §9; lmcb/study/accuracy_cost.py, analysis/accuracy_cost.py): fits, fronts,
verdict, collect, pipeline.

Synthetic inputs with known answers for the fit (a known slope), the Pareto front, the verdict
(ratios inside and outside the paper's 4-5x) and the collect step; one tiny real job and a tiny
benchmark; the Snakemake dry run of `accuracy_cost` at the smoke profile.
"""
import copy
import json
import math
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from lmcb.analysis import accuracy_cost as aca
from lmcb.study import accuracy_cost as ac
from conftest import EXPERIMENTS, ROOT

STUDY_FILE = EXPERIMENTS / "accuracy_cost.yaml"


@pytest.fixture(scope="module")
def study():
    return ac.load_study(STUDY_FILE)


# --- convergence order ----------------------------------------------------------------------------
@pytest.mark.parametrize("order", [0.5, 1.0, 2.0, 4.0])
def test_convergence_order_recovers_a_known_slope(order):
    res = np.array([100.0, 141.0, 200.0])
    assert aca.convergence_order(res, 3.0 * res**-order) == pytest.approx(order, rel=1e-12)


def test_convergence_order_is_least_squares_and_skips_bad_points():
    res = [10.0, 20.0, 40.0, 80.0]
    noisy = [1.0, 0.26, 0.0624, 0.0157]          # ~ r^-2 with scatter
    expected = -np.polyfit(np.log(res), np.log(noisy), 1)[0]
    assert aca.convergence_order(res, noisy) == pytest.approx(expected)
    # A failed run (None / NaN) and an exact zero are left out; the rest still fits.
    assert aca.convergence_order(res, [1.0, None, float("nan"), 1.0 / 64]) == pytest.approx(2.0)
    assert aca.convergence_order(res, [0.0, 0.25, 0.0625, 0.0]) == pytest.approx(2.0)
    assert math.isnan(aca.convergence_order(res, [1.0, None, None, None]))
    assert math.isnan(aca.convergence_order([1.0, 2.0], [1e-16, 1e-16], floor=1e-13))  # round-off: no order


# --- Pareto front --------------------------------------------------------------------------------------
def test_pareto_front_of_a_synthetic_set():
    costs = [1.0, 2.0, 3.0, 4.0, 2.0, float("nan"), 5.0, 4.0]
    errs = [5.0, 3.0, 4.0, 1.0, 3.5, 0.1, 1.0, 1.0]
    front = aca.pareto_front(costs, errs)
    # (1,5) cheapest; (2,3) beats (3,4) and (2,3.5); (4,1) beats (5,1); a NaN cost is never on it;
    # the duplicate (4,1) points dominate neither each other.
    assert front.tolist() == [True, True, False, True, False, False, False, True]


def test_pareto_front_handles_none_and_empty():
    assert aca.pareto_front([], []).tolist() == []
    assert aca.pareto_front([None, 1.0], [1.0, None]).tolist() == [False, False]


# --- verdict --------------------------------------------------------------------------------------------
def _bench(werf_ns, w3_ns, w1_ns, werf_nn=460.0, compact_nn=56.0):
    def entry(ns, nn):
        return {"status": "ok", "error": None, "ns_per_particle_step": ns, "neighbours_mean": nn,
                "ns_per_pair": ns / nn}
    return {"n": 4096, "rounds": 5, "numba_threads": 1,
            "choices": {"erf-const-av": entry(werf_ns, werf_nn), "cubic-const-av": entry(w3_ns, compact_nn),
                        "wendland_c2-const-av": entry(w1_ns, compact_nn)}}


def test_verdict_confirmed_when_ratios_lie_in_the_paper_range(study):
    word, text = aca.verdict_paragraph(_bench(4500.0, 1000.0, 1100.0), study["claim"])
    assert word == "confirmed"
    assert "**Verdict: confirmed.**" in text and "not confirmed" not in text
    assert "4.50x W3" in text and "4.09x W1" in text


def test_verdict_not_confirmed_above_and_below(study):
    word, text = aca.verdict_paragraph(_bench(10600.0, 1000.0, 1000.0), study["claim"])
    assert word == "not confirmed" and "**Verdict: not confirmed.**" in text
    assert "10.60x W3" in text and "above the band" in text
    word, text = aca.verdict_paragraph(_bench(2000.0, 1000.0, 1000.0), study["claim"])
    assert word == "not confirmed" and "below the band" in text
    # One compact kernel inside, one outside: not confirmed.
    word, _ = aca.verdict_paragraph(_bench(5000.0, 1000.0, 500.0), study["claim"])
    assert word == "not confirmed"


def test_verdict_band_edges_and_missing_werf(study):
    lo, hi = aca.claim_band(study["claim"])
    assert (lo, hi) == pytest.approx((3.0, 6.25))
    assert aca.verdict_word([lo, hi], (lo, hi)) == "confirmed"
    assert aca.verdict_word([hi * 1.01], (lo, hi)) == "not confirmed"
    bench = _bench(5000.0, 1000.0, 1000.0)
    bench["choices"]["erf-const-av"] = {"status": "failed", "error": "HealthError: time step collapsed"}
    word, text = aca.verdict_paragraph(bench, study["claim"])
    assert word == "cannot be judged" and "time step collapsed" in text


# --- the study file ---------------------------------------------------------------------------------------
def test_h_scale_is_the_grids_constant_h_ratio(study):
    from lmcb.engine.scene import load_yaml

    grid = load_yaml((ROOT / "experiments" / "grid.yaml").read_text())
    h = grid["constant_h"]
    for kernel, scale in study["h_scale"].items():
        assert scale == pytest.approx(h[kernel] / h["cubic"]), kernel


@pytest.mark.parametrize("profile", ["smoke", "quick", "paper"])
def test_every_job_scene_is_valid(study, profile):
    from lmcb.engine.scene import load_scene

    jobs = ac.jobs(study, profile)
    assert len(jobs) == len(set(jobs))
    for choice, problem, res in jobs:
        scene = load_scene(ac.scene_path(study, problem), ac.scene_overrides(study, choice, problem, res, profile))
        c = study["choices"][choice]
        assert scene["physics"]["kernel"] == c.kernel and scene["physics"]["dissipation"] == c.dissipation
        assert scene["output"]["dt_snapshot"] == scene["time"]["t_end"]


def test_bad_study_file_is_refused(tmp_path, study):
    import yaml

    raw = yaml.safe_load(STUDY_FILE.read_text())
    raw["choices"]["cubic-const-av"]["dissipation"] = "av_mm"  # the id no longer spells the choice
    bad = tmp_path / "bad.yaml"
    bad.write_text(yaml.safe_dump(raw))
    with pytest.raises(ac.StudyError, match="should be named"):
        ac.load_study(bad)
    with pytest.raises(ac.StudyError, match="profile 'nope'"):
        ac.jobs(study, "nope")


# --- collect on synthetic job results ------------------------------------------------------------------------
def _job(choice, problem, res, status="completed", errors=None, loop_s=1.0, steps=100, n=400, nn=12.0):
    return {"choice": choice, "problem": problem, "resolution": float(res), "profile": "smoke", "status": status,
            "error": None if status == "completed" else "time step collapsed", "errors": errors or {},
            "loop_s": loop_s, "steps": steps, "particle_steps": steps * n, "s_per_particle_step": loop_s / (steps * n),
            "n_particles": n, "neighbours_mean": nn, "wall_s": loop_s + 0.1, "compile_s": 0.1}


def test_collect_writes_the_table_plot_and_verdict(tmp_path, study):
    files = []
    for choice, scale in (("cubic-const-av", 1.0), ("wendland_c2-const-av", 2.0)):
        for res in (100, 141, 200):
            errs = {"L1_rho": scale * 0.9 / res, "L1_v": scale * 3.0 / res**0.5, "L1_p": scale * 1.1 / res}
            files.append(_job(choice, "sod", res, errors=errs, loop_s=res / 100.0))
    files.append(_job("erf-const-av", "sod", 100, status="failed"))
    for res in (10, 12, 14):
        files.append(_job("cubic-const-av", "sedov", res, errors={"shock_radius": 2.0 / res, "density_peak": 0.7},
                          loop_s=0.01 * res**3, n=res**3))
        files.append(_job("erf-const-av", "sedov", res, errors={"shock_radius": 1.0 / res, "density_peak": 0.7},
                          loop_s=0.1 * res**3, n=res**3, nn=460.0))
    paths = []
    for k, job in enumerate(files):
        path = tmp_path / "runs" / f"{k}.json"
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(job))
        paths.append(path)
    bench = tmp_path / "bench.json"
    bench.write_text(json.dumps({**_bench(35000.0, 3400.0, 3400.0), "steps": 2, "load_average": [1.0, 1.0, 1.0]}))
    out = tmp_path / "out"
    result = ac.collect(study, "smoke", paths, bench, f"sqlite:///{tmp_path / 'absent.sqlite'}", out)
    for name in ("table.csv", "table.md", "runs.csv", "pareto.png", "verdict.md"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    import pandas as pd

    table = pd.read_csv(out / "table.csv")
    assert len(table) == 5  # cubic, W1, erf on Sod; cubic, erf on Sedov
    cubic = table[(table.choice == "cubic-const-av") & (table.problem == "sod")].iloc[0]
    assert cubic["L1_rho_order"] == pytest.approx(1.0) and cubic["L1_v_order"] == pytest.approx(0.5)
    assert cubic["L1_rho"] == pytest.approx(0.9 / 200)
    assert cubic["lmcb_case"] == "not run"
    erf_sod = table[(table.choice == "erf-const-av") & (table.problem == "sod")].iloc[0]
    assert erf_sod["completed"] == "0/1" and "failed" in erf_sod["status"]
    assert table[(table.choice == "erf-const-av") & (table.problem == "sedov")].iloc[0]["shock_radius_order"] == \
        pytest.approx(1.0)
    assert result["word"] == "not confirmed"  # 35000 / 3400 = 10.3x
    md = (out / "table.md").read_text()
    assert "| cubic-const-av | 3/3 |" in md and "not run" in md and "**Verdict: not confirmed.**" in md
    assert "no results database" in (out / "verdict.md").read_text()
    assert len(pd.read_csv(out / "runs.csv")) == len(files)


def test_collect_refuses_a_corrupt_job_file(tmp_path, study):
    bad = tmp_path / "bad.json"
    bad.write_text("{not json")
    with pytest.raises(ac.StudyError, match="not a readable job result"):
        ac.collect(study, "smoke", [bad], None, None, tmp_path / "out")


# --- real (tiny) runs -------------------------------------------------------------------------------------------
@pytest.mark.slow  # 67 s in CI; CI checks the study's plan (dry run) and collection, make test-slow the runs
def test_run_job_measures_a_small_sod(tmp_path, study):
    out = tmp_path / "cubic-const-av" / "sod-100.json"
    r = ac.run_job(study, "cubic-const-av", "sod", 100, "smoke", out)
    assert json.loads(out.read_text())["status"] == r["status"] == "completed"
    assert r["t_reached"] == pytest.approx(0.2) and r["steps"] > 10
    assert 0.0 < r["errors"]["L1_rho"] < 0.05
    assert r["loop_s"] > 0 and r["s_per_particle_step"] > 0 and r["neighbours_mean"] > 5
    assert not (out.with_suffix("") / "checkpoint.h5").exists()


@pytest.mark.slow  # ~125 s in CI (cold cache: the bench compiles its own variants); see test_run_job_measures_a_small_sod
def test_cost_bench_times_every_choice_on_the_same_particles(study):
    s = copy.deepcopy(study)
    s["profiles"]["tiny"] = {"bench": {"n_side": 8, "rounds": 2, "steps": 1}}
    choices = [s["choices"]["cubic-const-av"], s["choices"]["wendland_c2-const-av"]]
    r = ac.cost_bench(s, "tiny", choices=choices)
    for cid in ("cubic-const-av", "wendland_c2-const-av"):
        c = r["choices"][cid]
        assert c["status"] == "ok" and c["n"] == 512 and c["ns_per_particle_step"] > 0
        assert len(c["times"]) == 2
    # Equal supports (2h of W3 = h of W1): equal neighbour counts on the lattice.
    assert r["choices"]["cubic-const-av"]["neighbours_mean"] == pytest.approx(
        r["choices"]["wendland_c2-const-av"]["neighbours_mean"])


# --- the pipeline -------------------------------------------------------------------------------------------------
def test_snakemake_dry_run_lists_the_smoke_jobs(study):
    snakemake = Path(sys.executable).with_name("snakemake")
    exe = str(snakemake) if snakemake.exists() else shutil.which("snakemake")
    assert exe, "snakemake is a dependency of the project"
    res = subprocess.run([exe, "-n", "accuracy_cost", "--cores", "1", "--forceall", "--config", "profile=smoke"],
                         cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    plan = res.stdout + res.stderr
    counts = {}
    for line in plan.splitlines():
        parts = line.split()
        if len(parts) == 2 and parts[1].isdigit():
            counts[parts[0]] = int(parts[1])
    jobs = ac.jobs(study, "smoke")
    assert counts.get("accuracy_cost_run") == len(jobs)
    assert counts.get("accuracy_cost_bench") == 1 and counts.get("accuracy_cost_collect") == 1
    for choice, problem, res_label in jobs:
        assert f"accuracy_cost/runs/{choice}/{problem}-{res_label}.json" in plan
    assert "accuracy_cost/pareto.png" in plan and "accuracy_cost/verdict.md" in plan


def test_ring_l1_is_zero_at_the_sampled_start_and_sees_a_wrong_tau(tmp_path, study):
    """The smoothed estimator of :func:`ring_l1` on the initial rings (d = 1/71, where a plain
    histogram aliases): ~0 at tau0, and clearly not 0 against a profile twice as spread."""
    from lmcb.engine.ics import make_initial_conditions
    from lmcb.engine.scene import dump, load_scene
    from lmcb.engine.snapshots import write_snapshot
    from lmcb.engine.units import CODE_UNITS

    overrides = ac.scene_overrides(study, "cubic-const-none", "ring", 71, "quick")
    scene = load_scene(ac.scene_path(study, "ring"), overrides)
    a = make_initial_conditions(scene["initial_conditions"], 2, scene["physics"]["gamma"])
    n = a["mass"].size
    fields = {"ParticleIDs": np.arange(n), "Coordinates": a["pos"], "Velocities": a["vel"], "Masses": a["mass"],
              "Density": a["rho"], "InternalEnergy": a["eint"], "SmoothingLength": a["h"],
              "Pressure": np.zeros(n), "NeighbourCount": np.zeros(n, dtype=np.int32)}

    def l1_at(t, name):
        path = tmp_path / name
        write_snapshot(path, fields, time=t, step=0, dimension=2, case_id="ring", code_version="test",
                       config_yaml=dump(scene), units=dict(CODE_UNITS))
        return aca.ring_l1(path)["L1_sigma"]

    assert l1_at(0.0, "start.h5") < 2e-3
    tau0, nu = scene["initial_conditions"]["tau0"], scene["physics"]["viscosity"]["nu_shear"]
    assert l1_at(tau0 / (12 * nu), "spread.h5") > 0.1   # compared with the profile at 2 tau0
