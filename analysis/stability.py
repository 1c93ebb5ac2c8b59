"""The stability suite's judgement (issue 7; user demand 2): each hard case's own check, its verdict, the table.

``lmcb.study.stability`` reads the suite (``experiments/stability.yaml``) and runs each case; a
case names its check, a function of this module that compares the run with what the physics says
must happen (a pair that recedes, a ballistic drift, the exact Riemann solution, the Sedov
radius, ...), and :func:`judge` gives the verdict.

A case is **stable** when its run completes, every value stays finite, rho > 0 and eps > 0
(the engine's health check stops a run at the first violation, naming particle, step and
quantity), the energy error stays within its bound and its check passes. :func:`write_table`
writes ``stability.csv`` and ``stability.md`` (one row per case, with the health counters of
each record.json).
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from lmcb.engine.snapshots import list_snapshots, read_snapshot


# -- the cases' own checks: (passed, what was measured) -------------------------------------
def _snapshots(out: Path) -> list[dict]:
    return [read_snapshot(p) for p in list_snapshots(out)]


def _by_id(snap: dict, ids) -> np.ndarray:
    order = np.argsort(snap["fields"]["ParticleIDs"])
    return order[np.searchsorted(snap["fields"]["ParticleIDs"][order], ids)]


def pair_separates(scene: dict, record: dict, out: Path) -> tuple[bool, str]:
    """The two listed particles stay apart at every snapshot and recede at the end."""
    seps = []
    for snap in _snapshots(out):
        i, j = _by_id(snap, [0, 1])
        f = snap["fields"]
        dx = f["Coordinates"][i] - f["Coordinates"][j]
        seps.append(float(np.linalg.norm(dx)))
        recede = float(np.dot(dx, f["Velocities"][i] - f["Velocities"][j]))
    h = scene["initial_conditions"]["h"]
    ok = min(seps) > 1e-4 * h and recede > 0.0
    return ok, f"separation/h from {seps[0] / h:.3g} (min {min(seps) / h:.3g}) to {seps[-1] / h:.3g}, " + (
        "receding" if recede > 0 else "not receding")


def collision_compresses(scene: dict, record: dict, out: Path) -> tuple[bool, str]:
    """No interpenetration; the heat made in |x| < 0.5 matches the exact Riemann solution within 15 %.

    The scheme conserves energy and momentum, so the integral of rho eps over the shocked layer
    obeys the jump conditions however the AV spreads the shock; 15 % allows for the few smoothing
    lengths of spread front and for the plateau constant h cannot resolve at gamma = 1.01 (peak
    rho 26 against 165 at Mach 30). Measured: heat / exact 1.02-1.07.
    """
    from lmcb.exact import riemann

    snap = _snapshots(out)[-1]
    f = snap["fields"]
    ic = scene["initial_conditions"]
    gamma = scene["physics"]["gamma"]
    x = f["Coordinates"][:, 0]
    started_left = f["ParticleIDs"] < np.sum(np.arange(ic["x_lo"] + 0.5 / ic["n_per_length"], ic["x_hi"],
                                                       1.0 / ic["n_per_length"]) < ic["x0"])
    apart = x[started_left].max() < x[~started_left].min()
    grid = np.linspace(-0.5, 0.5, 20001)
    t = snap["header"]["Time"]
    exact = riemann.sample(grid, t, left=(ic["left"]["rho"], ic["left"]["v"], ic["left"]["p"]),
                           right=(ic["right"]["rho"], ic["right"]["v"], ic["right"]["p"]), gamma=gamma, x0=ic["x0"])
    e_exact = float(np.trapezoid(exact["p"] / (gamma - 1.0), grid))
    inside = np.abs(x) < 0.5
    e_sph = float(np.sum(f["Masses"][inside] * f["InternalEnergy"][inside]))
    ambient = 1.0 * ic["left"]["p"] / (gamma - 1.0)  # thermal energy of |x| < 0.5 before the collision
    gain_ratio = (e_sph - ambient) / (e_exact - ambient)
    ok = apart and abs(gain_ratio - 1.0) < 0.15
    return ok, (f"{'no interpenetration' if apart else 'STREAMS INTERPENETRATE'}; heat gained / exact "
                f"{gain_ratio:.4f}; peak rho {f['Density'].max():.3g} (exact plateau {exact['rho'].max():.3g})")


def sedov_contrast(scene: dict, record: dict, out: Path) -> tuple[bool, str]:
    """The deposit's eps is >= 1e6 x the ambient one, and the shock radius is within 12 % of R(t)."""
    from lmcb.analysis.verification import sedov_shock

    paths = list_snapshots(out)
    eint0 = read_snapshot(paths[0])["fields"]["InternalEnergy"]
    contrast = float(eint0.max() / eint0.min())
    s = sedov_shock(paths[-1])
    err = s["r_shock"] / s["r_exact"] - 1.0
    # 12 %: one lattice spacing of the 24^3 box is 12 % of R = 0.35 at t = 0.05, and the deposit spreads
    # over 2h = 0.1 (the blast is not yet point-like); measured +8.2 %.
    ok = contrast >= 1e6 and abs(err) < 0.12
    return ok, f"eps contrast {contrast:.3g}; R_shock / R_exact - 1 = {err:+.3f}"


def sod_matches_riemann(scene: dict, record: dict, out: Path) -> tuple[bool, str]:
    """L1(rho) on |x| < 0.5 against the exact solution below 0.04 (2x the 0.019 measured at 400 per length;
    the ordinary Sod tube gives 0.006 there: the stronger shock is smeared over more of the window)."""
    from lmcb.analysis.verification import sod_errors

    err = sod_errors(list_snapshots(out)[-1])
    ok = err["L1_rho"] < 0.04 and err["min_eint"] > 0.0
    return ok, f"L1 rho {err['L1_rho']:.4g}, v {err['L1_v']:.4g}, p {err['L1_p']:.4g}; min eps {err['min_eint']:.3g}"


def stream_reaches_ring(scene: dict, record: dict, out: Path) -> tuple[bool, str]:
    """Stream particles reach the ring's annulus, and the ring keeps most of its particles."""
    snaps = _snapshots(out)
    n_ring = snaps[0]["header"]["NumPart_ThisFile"][0]
    ic = scene["initial_conditions"]
    hits, kept = 0, 0
    for snap in snaps:
        f = snap["fields"]
        cyl = np.hypot(f["Coordinates"][:, 0], f["Coordinates"][:, 1])
        stream = f["ParticleIDs"] >= n_ring
        hits = max(hits, int(np.sum(stream & (np.abs(cyl - ic["radius"]) < 0.5 * ic["width"]))))
        kept = int(np.sum(~stream))
    ok = hits > 0 and kept >= 0.5 * n_ring
    return ok, f"{hits} stream particles inside the ring's annulus (most at one snapshot); ring {kept}/{n_ring} kept"


def both_shells_crossed(scene: dict, record: dict, out: Path) -> tuple[bool, str]:
    """One particle accreted and one lost in the first step, the two spectators (ids 2, 3) kept unchanged
    in number, the mass budget closed to round-off."""
    acc = record["accounting"]
    m0 = acc["initial"]["mass"]
    snaps = _snapshots(out)
    m_now = float(np.sum(snaps[-1]["fields"]["Masses"]))
    budget = abs(m_now + acc["accreted"]["mass"] + acc["lost"]["mass"] - m0) / m0
    first_after = snaps[1]["fields"]["ParticleIDs"] if len(snaps) > 1 else np.array([])
    kept = sorted(snaps[-1]["fields"]["ParticleIDs"].tolist())
    ok = (acc["accreted"]["count"] == 1 and acc["lost"]["count"] == 1 and kept == [2, 3] and budget < 1e-12
          and sorted(first_after.tolist()) == [2, 3])
    return ok, (f"accreted {acc['accreted']['count']}, lost {acc['lost']['count']}, kept ids {kept}; "
                f"mass budget {budget:.2g}")


def ballistic(scene: dict, record: dict, out: Path) -> tuple[bool, str]:
    """x(t) = x0 + v0 t, v constant, rho constant (summation: its self term m W(0)); to round-off."""
    from lmcb.engine.kernels import KERNELS

    snaps = _snapshots(out)
    first, last = snaps[0]["fields"], snaps[-1]["fields"]
    t = snaps[-1]["header"]["Time"] - snaps[0]["header"]["Time"]
    drift = np.abs(last["Coordinates"] - (first["Coordinates"] + first["Velocities"] * t)).max()
    kick = np.abs(last["Velocities"] - first["Velocities"]).max()
    ph = scene["physics"]
    ic = scene["initial_conditions"]
    if ph["density"] == "summation":
        rho_expected = ic["mass"] * float(KERNELS[ph["kernel"]].w(0.0, ic["h"], scene["dimension"]))
    else:
        rho_expected = ic["rho"]
    rho_err = abs(last["Density"][0] / rho_expected - 1.0)
    ok = drift < 1e-12 and kick == 0.0 and rho_err < 1e-12 and last["InternalEnergy"][0] == first["InternalEnergy"][0]
    return ok, f"position off by {drift:.2g}, velocity by {kick:.2g}, rho / expected - 1 = {rho_err:.2g}"


def h_capped(scene: dict, record: dict, out: Path) -> tuple[bool, str]:
    """h never exceeds h_max; particles at the cap have fewer than N_p neighbours (the cap binds)."""
    h_max = scene["physics"]["asph"]["h_max"]
    n_p = scene["physics"]["asph"]["n_p"]
    worst, capped, starved = 0.0, 0, 0
    for snap in _snapshots(out):
        f = snap["fields"]
        worst = max(worst, float(f["SmoothingLength"].max()))
        at_cap = f["SmoothingLength"] >= h_max * (1 - 1e-12)
        capped = int(at_cap.sum())
        starved = int(np.sum(f["NeighbourCount"][at_cap] < n_p))
    ok = worst <= h_max * (1 + 1e-12) and capped > 0 and starved == capped
    return ok, f"max h / h_max = {worst / h_max:.6f}; {capped} particles at the cap, {starved} with < N_p neighbours"


def ring_keeps_radius(scene: dict, record: dict, out: Path) -> tuple[bool, str]:
    """The mass-weighted mean radius stays within 1 % and the angular momentum within 1e-6."""
    snaps = _snapshots(out)

    def moments(snap):
        f = snap["fields"]
        x, v, m = f["Coordinates"], f["Velocities"], f["Masses"]
        r = np.hypot(x[:, 0], x[:, 1])
        lz = float(np.sum(m * (x[:, 0] * v[:, 1] - x[:, 1] * v[:, 0])))
        return float(np.sum(m * r) / np.sum(m)), lz

    (r0, l0), (r1, l1) = moments(snaps[0]), moments(snaps[-1])
    dr, dl = r1 / r0 - 1.0, abs(l1 / l0 - 1.0)
    ok = abs(dr) < 0.01 and dl < 1e-6
    return ok, f"mean radius {r0:.4f} -> {r1:.4f} ({dr:+.2e}); L_z drift {dl:.2e}"


def stiff_cycles_retried(scene: dict, record: dict, out: Path) -> tuple[bool, str]:
    """Block steps met the damped EoS's stiffness (cycles rejected and retried: ``rejected_steps``), and
    damped particles stepped below the cycle's shortest level (evaluations deeper than L)."""
    rejected = int(record["health"].get("rejected_steps") or 0)
    by_depth = (record.get("block_steps") or {}).get("evaluations_by_depth", [])
    deeper = sum(by_depth[scene["time"]["block_levels"] + 1:])
    return rejected > 0 and deeper > 0, f"{rejected} cycles retried; {deeper} evaluations below the cycle's levels"


def none(scene: dict, record: dict, out: Path) -> tuple[bool, str]:
    """No check beyond the health of the run."""
    return True, "health only"


CHECKS = {f.__name__: f for f in (none, pair_separates, collision_compresses, sedov_contrast, sod_matches_riemann,
                                  stream_reaches_ring, both_shells_crossed, ballistic, h_capped, ring_keeps_radius,
                                  stiff_cycles_retried)}


# -- running and judging --------------------------------------------------------------------
def judge(case, scene: dict, record: dict, out: Path) -> dict:
    """One table row: the record's health counters, the energy bound, the check, the verdict.

    ``case`` is a hard case of the suite (``lmcb.study.stability.HardCase``: its name, what, check,
    energy_bound and expect_error)."""
    health = record.get("health") or {}
    if case.expect_error is not None:
        clear = record["status"] == "failed" and case.expect_error in record.get("error", "")
        return {**_row(case, record, health), "verdict": "clear error" if clear else "UNSTABLE",
                "check": "expect_error", "check_passed": clear,
                "check_detail": f"expected an error containing {case.expect_error!r}; got status "
                                f"{record['status']}: {record.get('error', '')}"}
    completed = record["status"] == "completed"
    check_ok, check_detail = False, "not run (the run did not complete)"
    if completed:
        try:
            check_ok, check_detail = CHECKS[case.check](scene, record, out)
        except (ValueError, KeyError, IndexError, OSError) as exc:
            check_ok, check_detail = False, f"check failed to evaluate: {exc.__class__.__name__}: {exc}"
    e_err = health.get("energy_error")
    within = e_err is not None and math.isfinite(e_err) and e_err <= case.energy_bound
    finite = health.get("nonfinite_events", 1) == 0
    positive = (health.get("min_density") is None or health["min_density"] > 0) and (
        health.get("min_internal_energy") is None or health["min_internal_energy"] > 0)
    stable = completed and finite and positive and within and check_ok
    return {**_row(case, record, health), "verdict": "stable" if stable else "UNSTABLE",
            "check": case.check, "check_passed": check_ok, "check_detail": check_detail}


def _row(case, record: dict, health: dict) -> dict:
    return {"case": case.name, "verdict": None, "status": record["status"],
            "t_reached": record.get("t_reached"), "t_end": record.get("t_end"), "steps": record.get("steps"),
            "particle_steps": record.get("particle_steps"), "wall_s": record.get("wall_s"),
            "nonfinite_events": health.get("nonfinite_events"), "min_density": health.get("min_density"),
            "min_internal_energy": health.get("min_internal_energy"), "energy_error": health.get("energy_error"),
            "energy_bound": case.energy_bound, "rejected_steps": health.get("rejected_steps"),
            "min_dt": health.get("min_dt"), "merged_pairs": health.get("merged_pairs"),
            "error": record.get("error", ""), "what": case.what}


def write_table(rows: list[dict], out_dir) -> pd.DataFrame:
    """stability.csv (every column), stability.md and stability.html (the health columns), each written atomically."""
    import pandas as pd  # here: every `lmcb` command builds this module's parser, few need pandas

    from lmcb.engine.atomic import write_text_atomic

    df = pd.DataFrame(rows)
    note = ("One row per hard case of experiments/stability.yaml (docs/stability.md). *stable*: the run "
            "completed, stayed finite with rho > 0 and eps > 0, kept |dE|/E within its bound and passed its "
            "own check (check_detail). Counters from each run's record.json.")
    cols = ["case", "verdict", "status", "t_reached", "steps", "particle_steps", "wall_s", "min_density",
            "min_internal_energy", "energy_error", "energy_bound", "rejected_steps", "min_dt", "check_detail"]
    from lmcb.analysis.tables import html_table

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    write_text_atomic(out_dir / "stability.csv", df.to_csv(index=False))
    shown = df[[c for c in cols if c in df]]
    md = shown.to_markdown(index=False, floatfmt=".3g")
    write_text_atomic(out_dir / "stability.md", f"# Stability suite\n\n{note}\n\n{md}\n")
    write_text_atomic(out_dir / "stability.html", html_table(shown, "Stability suite", note, ".3g"))
    return df
