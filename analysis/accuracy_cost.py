"""What accuracy costs in time (SPEC §9): the measures, fits, verdict and tables of the study.

The study (``experiments/accuracy_cost.yaml``) is run by ``lmcb.study.accuracy_cost``: each job
runs one (choice, problem, resolution), and an interleaved benchmark times every choice on one
lattice. This module measures and judges what they wrote:

Accuracy measures (each at three resolutions; convergence order = least-squares slope of
log error against log resolution, :func:`convergence_order`):

* Table A.1 (App. A.2): E = 1 - sum_j W(|x_j|) dx over the kernel's support, dx/h as in the
  study file (:func:`lmcb.analysis.kernel_products.summation_error`).
* Sod (1D): L1 of rho, v, p against the exact Riemann solution on |x| < 0.5
  (:func:`lmcb.analysis.verification.sod_errors`).
* Sedov-Taylor (3D): |R_shock / R_exact - 1| and |rho_peak / rho_peak_exact - 1| with
  rho_peak_exact = (gamma + 1)/(gamma - 1) rho (:func:`lmcb.analysis.verification.sedov_shock`).
* Keplerian ring (2D): L1(Sigma) / M against Lynden-Bell & Pringle at tau = tau0 + 12 nu t / R0^2
  (:func:`ring_l1`, the measure of ``tests/test_ring.py``).

Cost measures: loop wall time (``wall_s - compile_s`` of the run record, after the warm-up),
wall time per particle-step, mean neighbours per particle (the snapshot's ``NeighbourCount``),
the benchmark's time per particle-step and per pair, and the LMCB case's time to t_end from the
results database (``lmcb.analysis.db``), when it has been run.

Then the table (:func:`table_rows`, :func:`markdown`), the cost-accuracy plot with its Pareto
front (:func:`plot_pareto`) and the verdict on the paper's claim that Werf costs 4-5x the
compact kernels (§3.2, §5.1; :func:`verdict_paragraph`).

A resolution is particles per unit length throughout: ``n_per_length`` (Sod), ``n_side`` of the
unit box (Sedov), 1 / spacing (ring), h / dx (Table A.1).
"""
from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np

from lmcb.caseid import format_resolution, parse_choice

PROBLEMS = ("sod", "sedov", "ring")
#: Table A.1 entries below this are float64 round-off (W3's exact E is 0): no order is fitted.
A1_ROUNDOFF = 1e-13
#: Short labels of the kernels (the paper's names, SPEC §2).
KERNEL_LABELS = {"cubic": "W3", "wendland_c2": "W1", "fulk_quinn": "W2", "gauss": "WG", "erf": "Werf"}


class StudyError(ValueError):
    """The study file is inconsistent, or a request names something it does not define."""


# --- accuracy of one run ---------------------------------------------------------------------------
#: Width of the radial smoothing of Sigma, in initial ring spacings (:func:`ring_l1`).
RING_SMOOTHING = 2.0


def _gauss(x, w):
    return np.exp(-0.5 * (x / w) ** 2) / (math.sqrt(2.0 * math.pi) * w)


def ring_l1(path, r_lo: float = 0.3, r_hi: float = 1.9, n_grid: int = 161) -> dict:
    """L1(Sigma) / M of a ring snapshot against Lynden-Bell & Pringle (Pringle 1981, Eq. 2.13).

    The particles sit on rings (spacing d) that drift radially, so a histogram of R aliases: a bin
    holds a varying number of rings and Sigma jumps by tens of per cent from bin to bin (measured:
    L1 = 0.35 at d = 1/71 beside 0.13 at 1/50 and 1/100, with the same second moment). Both sides
    are therefore smoothed in R by the same Gaussian of width ``RING_SMOOTHING`` d:
    Sigma_w(R) = sum_j m_j g(R - R_j) / (2 pi R) and the exact 2 pi R Sigma convolved with g, on a
    grid of [r_lo, r_hi] R0; L1 = sum |Sigma_w - Sigma_exact,w| / sum Sigma_exact,w. The start
    (tau0) then agrees to ~1e-3. tau = tau0 + 12 nu t / R0^2, nu = ``physics.viscosity.nu_shear``.
    """
    import yaml

    from lmcb.exact.lbp import surface_density
    from lmcb.engine.snapshots import read_snapshot

    snap = read_snapshot(path)
    scene = yaml.safe_load(snap["config_yaml"])
    ic = scene["initial_conditions"]
    nu = scene["physics"]["viscosity"]["nu_shear"]
    r0 = ic["r0"]
    t = snap["header"]["Time"]
    tau = ic["tau0"] + 12.0 * nu * t / r0**2
    w = RING_SMOOTHING * float(ic["spacing"])
    f = snap["fields"]
    r = np.hypot(f["Coordinates"][:, 0], f["Coordinates"][:, 1])
    grid = np.linspace(r_lo * r0, r_hi * r0, n_grid)
    sigma = np.array([np.sum(f["Masses"] * _gauss(rc - r, w)) for rc in grid]) / (2 * np.pi * grid)
    fine = np.arange(max(1e-6, r_lo * r0 - 6 * w), r_hi * r0 + 6 * w, w / 10.0)
    ring = 2 * np.pi * fine * surface_density(fine, tau, ic["ring_mass"], r0) * (w / 10.0)
    exact = np.array([np.sum(ring * _gauss(rc - fine, w)) for rc in grid]) / (2 * np.pi * grid)
    return {"time": t, "tau": tau, "L1_sigma": float(np.sum(np.abs(sigma - exact)) / np.sum(exact))}


def problem_errors(problem: str, path, resolution=None) -> dict:
    """The problem's error measures (the study's ``metrics``) of a final snapshot."""
    from lmcb.analysis.verification import sedov_shock, sod_errors

    if problem == "sod":
        e = sod_errors(path)
        return {k: e[k] for k in ("L1_rho", "L1_v", "L1_p")}
    if problem == "sedov":
        # Bins of half a lattice spacing (the verification's 50 bins are 0.3 spacing at 32^3).
        nbins = max(10, int(round(float(resolution)))) if resolution else 50
        s = sedov_shock(path, nbins=nbins)
        # The fits use |error|; the signed values (runs.csv) show where one crosses zero, which
        # makes a local order meaningless.
        return {"shock_radius": abs(s["r_shock"] / s["r_exact"] - 1.0),
                "density_peak": abs(s["rho_peak"] / s["rho_peak_exact"] - 1.0),
                "shock_radius_signed": s["r_shock"] / s["r_exact"] - 1.0,
                "density_peak_signed": s["rho_peak"] / s["rho_peak_exact"] - 1.0,
                "r_shock": s["r_shock"], "r_exact": s["r_exact"], "rho_peak": s["rho_peak"],
                "rho_peak_exact": s["rho_peak_exact"]}
    if problem == "ring":
        return {"L1_sigma": ring_l1(path)["L1_sigma"]}
    raise StudyError(f"unknown problem {problem!r} (known: {', '.join(PROBLEMS)})")


def snapshot_neighbours(path) -> dict:
    from lmcb.engine.snapshots import read_snapshot

    snap = read_snapshot(path)
    nn = np.asarray(snap["fields"]["NeighbourCount"], dtype=float)
    return {"n_particles": int(nn.size), "neighbours_mean": float(nn.mean()) if nn.size else None,
            "neighbours_median": float(np.median(nn)) if nn.size else None, "snapshot_time": snap["header"]["Time"]}


# --- Table A.1 ----------------------------------------------------------------------------------------
def table_a1_errors(kernel: str, spacings) -> dict:
    """E(dx/h) of Table A.1 over the kernel's whole support (Werf: 4h), keyed by dx/h."""
    from lmcb.analysis.kernel_products import summation_error
    from lmcb.engine.kernels import get_kernel

    window = float(get_kernel(kernel).support)
    return {float(dx): summation_error(kernel, float(dx), window) for dx in spacings}


# --- fits and fronts -----------------------------------------------------------------------------------
def convergence_order(resolutions, errors, floor: float = 0.0) -> float:
    """Order p of error ~ resolution^-p: minus the least-squares slope of log error on log resolution.

    Errors that are not finite or not above ``floor`` (a failed run, an exact zero, round-off)
    are left out; with fewer than two points left the order is NaN.
    """
    r = np.asarray(resolutions, dtype=float)
    e = np.abs(np.asarray([np.nan if x is None else x for x in errors], dtype=float))
    ok = np.isfinite(r) & (r > 0) & np.isfinite(e) & (e > floor)
    if ok.sum() < 2 or np.ptp(r[ok]) == 0:
        return math.nan
    slope = np.polyfit(np.log(r[ok]), np.log(e[ok]), 1)[0]
    return float(-slope)


def pareto_front(costs, errors) -> np.ndarray:
    """Mask of the points no other point beats in both cost and error (smaller is better in both).

    A point is dominated when another costs no more and errs no more, and is strictly better in
    one. Points with a non-finite cost or error are never on the front.
    """
    c = np.asarray([np.nan if x is None else x for x in costs], dtype=float)
    e = np.asarray([np.nan if x is None else x for x in errors], dtype=float)
    valid = np.isfinite(c) & np.isfinite(e)
    front = valid.copy()
    for i in np.flatnonzero(valid):
        others = valid & (c <= c[i]) & (e <= e[i]) & ((c < c[i]) | (e < e[i]))
        front[i] = not others.any()
    return front


def _run_summary(run: dict) -> dict:
    from lmcb.analysis.db import loop_cost

    loop, steps = loop_cost(run)
    return {"case_id": run.get("case_id"), "profile": run.get("profile"), "status": run.get("status"),
            "wall_s": run.get("wall_s"), "loop_s": loop, "t_end": run.get("t_end"), "t_reached": run.get("t_reached"),
            "n_final": run.get("n_final"), "particle_steps": steps, "steps": run.get("steps"),
            "s_per_particle_step": loop / steps if steps else None, "code_version": run.get("code_version")}


def lmcb_runs(db_url: str | None, case_lists: dict, profiles) -> tuple[dict, str | None]:
    """For each key, the latest run of the first of its case ids found in the first profile that has one.

    Returns ``({key: summary or None}, problem)``; ``problem`` says why nothing could be read
    (no database, unreadable) and is None otherwise. Reading never creates a database.
    """
    from lmcb.analysis.db import DatabaseError, connect

    found = {key: None for key in case_lists}
    try:
        db = connect(db_url or None, create=False)
    except Exception as exc:  # a missing file, an unreachable server: the column says so
        return found, f"no results database ({exc.__class__.__name__}: {exc})"
    try:
        for key, cases in case_lists.items():
            for profile in profiles:
                hit = next((r for r in (db.latest_run(c, profile) for c in cases) if r is not None), None)
                if hit is not None:
                    found[key] = _run_summary(hit)
                    break
    except DatabaseError as exc:
        return found, f"results database unreadable ({exc})"
    finally:
        db.close()
    return found, None


# --- the verdict -------------------------------------------------------------------------------------------
def claim_band(claim: dict) -> tuple[float, float]:
    """The paper's ratio range widened by the timing scatter: (lo (1 - s), hi (1 + s))."""
    lo, hi = claim["ratio"]
    s = float(claim.get("scatter", 0.0))
    return lo * (1.0 - s), hi * (1.0 + s)


def _ratio(a, b):
    return a / b if a and b and math.isfinite(a) and math.isfinite(b) else None


def werf_ratios(bench: dict, claim: dict) -> dict:
    """Werf / compact ratios of the benchmark: per particle-step, per pair, and of neighbours."""
    ch = bench.get("choices", {})
    w = ch.get(claim["werf"]) or {}
    out = {}
    for cid in claim["compact"]:
        c = ch.get(cid) or {}
        out[cid] = {"per_particle_step": _ratio(w.get("ns_per_particle_step"), c.get("ns_per_particle_step")),
                    "per_pair": _ratio(w.get("ns_per_pair"), c.get("ns_per_pair")),
                    "neighbours": _ratio(w.get("neighbours_mean"), c.get("neighbours_mean")),
                    "werf_ns": w.get("ns_per_particle_step"), "compact_ns": c.get("ns_per_particle_step"),
                    "werf_neighbours": w.get("neighbours_mean"), "compact_neighbours": c.get("neighbours_mean"),
                    "werf_status": w.get("status", "not run"), "compact_status": c.get("status", "not run"),
                    "werf_error": w.get("error"), "compact_error": c.get("error")}
    return out


def verdict_word(ratios, band) -> str:
    """``confirmed`` when every ratio lies in the band, ``not confirmed`` when one does not,
    ``cannot be judged`` without any ratio."""
    values = [r for r in ratios if r is not None and math.isfinite(r)]
    if not values:
        return "cannot be judged"
    lo, hi = band
    return "confirmed" if all(lo <= r <= hi for r in values) else "not confirmed"


def _kernel_name(cid: str) -> str:
    return KERNEL_LABELS.get(parse_choice(cid).kernel, cid)


def verdict_paragraph(bench: dict, claim: dict, sedov_pairs: dict | None = None, lmcb: dict | None = None,
                      lmcb_problem: str | None = None) -> tuple[str, str]:
    """The verdict on "Werf costs 4-5x the compact kernels at equal particle numbers" (paper §3.2, §5.1).

    The verdict rests on the interleaved benchmark (same particles, same process, same load):
    Werf's wall time per particle-step over each compact kernel's (:func:`verdict_word`). It is
    split exactly into the neighbour ratio times the per-pair ratio, which says where the cost
    comes from. ``sedov_pairs`` (the full Sedov runs at their largest common resolution:
    ``{compact_id: {"werf": job, "compact": job}}``) and ``lmcb`` (the binary's runs from the
    results database: ``{"werf": summary, compact_case: summary}``) are reported beside it.
    Returns ``(word, paragraph)``, word ``confirmed``, ``not confirmed`` or ``cannot be judged``.
    """
    band = claim_band(claim)
    lo, hi = claim["ratio"]
    ratios = werf_ratios(bench, claim)
    word = verdict_word([r["per_particle_step"] for r in ratios.values()], band)
    parts = [f"**Verdict: {word}.** The paper finds Werf runs \"at least ~{lo:g}-{hi:g} times longer\" than "
             f"compact-kernel runs at comparable particle numbers (§3.2, §5.1); judged here on wall time per "
             f"particle-step, Werf / compact, against {band[0]:.3g}-{band[1]:.3g} ({lo:g}-{hi:g} widened by the "
             f"{100 * claim.get('scatter', 0):.0f} % timing scatter of this machine)."]
    parts += _benchmark_sentences(bench, claim, ratios, band, word)
    sedov = _sedov_runs_sentence(sedov_pairs)
    if sedov:
        parts.append(sedov)
    if lmcb_problem:
        parts.append(f"LMCB runs: not read ({lmcb_problem}).")
    elif lmcb is not None:
        parts.append(_lmcb_runs_sentence(lmcb, claim))
    return word, " ".join(parts)


def _benchmark_sentences(bench: dict, claim: dict, ratios: dict, band: tuple, word: str) -> list[str]:
    """The interleaved benchmark's ratio against each compact kernel, split into neighbours x cost per
    pair; and, when the verdict is "not confirmed", which kernels fall outside the band and why."""
    threads = bench.get("numba_threads")
    bits, sides = [], []
    for cid, r in ratios.items():
        name = _kernel_name(cid)
        x = r["per_particle_step"]
        if x is None:
            failed = [f"{c} {st}" + (f" ({_short(e, 120)})" if e else "") for c, st, e in
                      ((claim["werf"], r["werf_status"], r["werf_error"]), (cid, r["compact_status"], r["compact_error"]))
                      if st != "ok"]
            bits.append(f"against {name} there is no ratio ({'; '.join(failed) or 'no timing'})")
            continue
        side = "inside" if band[0] <= x <= band[1] else "above" if x > band[1] else "below"
        sides.append((name, side))
        bits.append(f"Werf costs {x:.2f}x {name} ({r['werf_ns']:.0f} vs {r['compact_ns']:.0f} ns per particle-step, "
                    f"{side} the band) = {r['neighbours']:.2f}x the neighbours ({r['werf_neighbours']:.0f} vs "
                    f"{r['compact_neighbours']:.0f}) x {r['per_pair']:.2f}x the cost per pair")
    parts = [f"In the interleaved benchmark (3D periodic lattice with random velocities, {bench.get('n')} "
             f"particles for every kernel, "
             f"Werf with W3's h, W3 and W1 with equal supports; median of {bench.get('rounds')} rounds, "
             f"{threads} numba thread{'s' if threads != 1 else ''}): " + "; ".join(bits) + "."]
    if word == "not confirmed":
        off = [f"{n} ({side})" for n, side in sides if side != "inside"]
        parts.append("Outside the band: " + ", ".join(off) + "; with W3's h, Werf's 4h support holds (4/2)^3 = 8x "
                     "W3's neighbours in 3D, so the ratio is set by the neighbour count unless a Werf pair is "
                     "much cheaper than a compact one.")
    return parts


def _sedov_runs_sentence(sedov_pairs: dict | None) -> str | None:
    """The full Sedov runs' ratios (per particle-step, to t_end, in steps), reported beside the verdict;
    None without runs."""
    runs = []
    for cid, pair in (sedov_pairs or {}).items():
        w, c = pair.get("werf") or {}, pair.get("compact") or {}
        name = _kernel_name(cid)
        if w.get("status") != "completed" or c.get("status") != "completed":
            runs.append(f"vs {name} no ratio (Werf {w.get('status')}, {name} {c.get('status')})")
            continue
        per = _ratio(w.get("s_per_particle_step"), c.get("s_per_particle_step"))
        tot = _ratio(w.get("loop_s"), c.get("loop_s"))
        st = _ratio(w.get("steps"), c.get("steps"))
        runs.append(f"vs {name} at {format_resolution(w['resolution'])}^3 particles {_fmt(per, '.2f')}x per "
                    f"particle-step and {_fmt(tot, '.2f')}x in time to t_end ({_fmt(st, '.2f')}x the steps)")
    if not runs:
        return None
    return ("The full Sedov runs (separate jobs, so their timings carry the machine's load): Werf "
            + "; ".join(runs) + ".")


def _lmcb_runs_sentence(lmcb: dict, claim: dict) -> str:
    """The binary's Werf run against each compact case from the results database, reported beside the
    verdict (runs under 1e6 particle-steps are flagged: the interpreter, not the kernel, times them)."""
    w = lmcb.get("werf")
    if w is None:
        return f"LMCB runs: {claim['lmcb_werf']} not run (no run in the results database)."
    texts = []
    for case in claim["lmcb_compact"]:
        c = lmcb.get(case)
        if c is None:
            texts.append(f"{case} not run")
            continue
        per = _ratio(w["s_per_particle_step"], c["s_per_particle_step"])
        tot = _ratio(w["wall_s"], c["wall_s"])
        few = min(w["particle_steps"], c["particle_steps"]) < 1_000_000
        texts.append(f"vs {case} ({c['profile']}, {c['status']}, N = {c['n_final']}): "
                     f"{_fmt(per, '.2f')}x per particle-step, {_fmt(tot, '.2f')}x in time to t_end"
                     + (" (under 1e6 particle-steps: timed mostly by the interpreter, not judged)" if few else ""))
    return (f"LMCB runs from the results database: {claim['lmcb_werf']} ({w['profile']}, {w['status']}, "
            f"N = {w['n_final']}) " + "; ".join(texts) + ".")


# --- collecting the study ----------------------------------------------------------------------------------
def _metric_names(study: dict, problem: str) -> list[str]:
    return list(study["problems"][problem]["metrics"])


def table_rows(study: dict, runs: list[dict], bench: dict, lmcb: dict, a1: dict, skipped=()) -> list[dict]:
    """One row per (choice, problem): errors at the finest completed resolution, their orders, and the costs.

    ``skipped``: the (choice, problem, resolution label) the profile leaves out, noted in the row.
    """
    rows = []
    by_key: dict = {}
    for r in runs:
        by_key.setdefault((r["choice"], r["problem"]), []).append(r)
    for (cid, problem), rs in by_key.items():
        choice = study["choices"][cid]
        rs = sorted(rs, key=lambda r: r["resolution"])
        ok = [r for r in rs if r["status"] == "completed"]
        bad = [r for r in rs if r["status"] != "completed"]
        status = "ok" if not bad else "; ".join(
            f"{r['status']} at {format_resolution(r['resolution'])}: {_short(r.get('error'))}" for r in bad)
        skips = sorted((float(res) for c, p, res in skipped if (c, p) == (cid, problem)))
        if skips:
            status += f"; {' '.join(format_resolution(x) for x in skips)} skipped (too long for the profile)"
        row = {"choice": cid, "kernel": choice.kernel, "adaptive": choice.adaptive, "dissipation": choice.dissipation,
               "refine": choice.refine, "problem": problem,
               "resolutions": " ".join(format_resolution(r["resolution"]) for r in rs),
               "completed": f"{len(ok)}/{len(rs)}" + (f" (+{len(skips)} skipped)" if skips else ""), "status": status}
        finest = ok[-1] if ok else None
        for m in _metric_names(study, problem):
            row[m] = finest["errors"].get(m) if finest else None
            row[f"{m}_order"] = convergence_order([r["resolution"] for r in ok], [r["errors"].get(m) for r in ok])
        last = finest or (rs[-1] if rs else None)
        row.update({"finest_resolution": last["resolution"] if last else None,
                    "n_particles": last.get("n_particles") if last else None,
                    "loop_s": last.get("loop_s") if last else None,
                    "us_per_particle_step": (1e6 * last["s_per_particle_step"]
                                             if last and last.get("s_per_particle_step") else None),
                    "neighbours": last.get("neighbours_mean") if last else None})
        b = (bench.get("choices") or {}).get(cid) or {}
        row.update({"bench_ns_per_particle_step": b.get("ns_per_particle_step"),
                    "bench_neighbours": b.get("neighbours_mean"),
                    "bench_ns_per_pair": b.get("ns_per_pair"), "bench_status": b.get("status", "not run")})
        e = a1.get(choice.kernel, {})
        row.update({"tableA1_E": e.get("E_finest"), "tableA1_order": e.get("order")})
        l = lmcb.get(cid)
        row.update({"lmcb_case": l["case_id"] if l else "not run", "lmcb_profile": l["profile"] if l else None,
                    "lmcb_status": l["status"] if l else None, "lmcb_wall_s": l["wall_s"] if l else None,
                    "lmcb_t_end": l["t_end"] if l else None, "lmcb_n_final": l["n_final"] if l else None,
                    "lmcb_us_per_particle_step": 1e6 * l["s_per_particle_step"] if l and l["s_per_particle_step"] else None})
        rows.append(row)
    order = {cid: i for i, cid in enumerate(study["choices"])}
    rows.sort(key=lambda r: (PROBLEMS.index(r["problem"]), order[r["choice"]]))
    return rows


def table_a1_summary(study: dict, kernels) -> dict:
    """Table A.1 errors of each kernel at the study's spacings, the finest one and the order in h/dx."""
    spacings = [float(x) for x in study["table_a1_spacings"]]
    out = {}
    for k in kernels:
        e = table_a1_errors(k, spacings)
        finest = min(spacings)
        out[k] = {"E": e, "E_finest": e[finest], "dx_finest": finest,
                  "order": convergence_order([1.0 / dx for dx in spacings], [e[dx] for dx in spacings], A1_ROUNDOFF)}
    return out


def _short(msg, n: int = 90) -> str:
    msg = (msg or "").replace("\n", " ").replace("|", "/")
    return msg if len(msg) <= n else msg[: n - 1] + "…"


def _fmt(x, spec: str = ".3g") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "–"
    return format(x, spec)


def markdown(study: dict, profile: str, rows: list[dict], bench: dict, a1: dict, verdict: str,
             lmcb_problem: str | None) -> str:
    """The Markdown table: accuracy per problem, then cost per choice, Table A.1, and the verdict."""
    lines = [f"# Accuracy and cost ({profile} profile)", "",
             f"Study file `{Path(study['path']).name}`; generated by `lmcb accuracy-cost collect` "
             "(docs/accuracy_cost.md). Errors at the finest completed resolution; order = least-squares slope of "
             "log error vs log resolution (particles per unit length) over the completed resolutions. Cost at the "
             "finest resolution: loop wall time (compilation excluded), per particle-step, mean neighbours. "
             "Timings of separate jobs scatter with the machine's load; the benchmark below is interleaved.", ""]
    titles = {"sod": "Sod shock tube (1D, gamma = 1.4, t = 0.2, L1 on |x| < 0.5)",
              "sedov": "Sedov-Taylor blast (3D, gamma = 5/3): |R/R_exact - 1|, |rho_peak/rho_peak_exact - 1|",
              "ring": "Viscous Keplerian ring (2D, constant nu of the ring scene): L1(Sigma)/M against Lynden-Bell & Pringle"}
    for problem in PROBLEMS:
        prow = [r for r in rows if r["problem"] == problem]
        if not prow:
            continue
        metrics = _metric_names(study, problem)
        head = ["choice", "runs", *[f"{m} (order)" for m in metrics], "N", "loop s", "µs / particle-step",
                "neighbours", "status"]
        lines += [f"## {titles[problem]}", "", f"Resolutions: {prow[0]['resolutions']}.", "",
                  "| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
        for r in prow:
            cells = [r["choice"], r["completed"], *[f"{_fmt(r[m])} ({_fmt(r[m + '_order'], '.2f')})" for m in metrics],
                     _fmt(r["n_particles"], "d") if r["n_particles"] else "–", _fmt(r["loop_s"], ".3g"),
                     _fmt(r["us_per_particle_step"], ".3g"), _fmt(r["neighbours"], ".1f"), _short(r["status"], 120)]
            lines.append("| " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["## Cost per choice", "",
              f"Benchmark: 3D periodic lattice (the Sedov scene's) with random velocities, {bench.get('n')} particles, "
              "every choice stepped in turn in one process "
              f"(median of {bench.get('rounds')} rounds x {bench.get('steps')} steps, {bench.get('numba_threads')} "
              f"thread(s), load average {', '.join(f'{x:.1f}' for x in bench.get('load_average', []))}). "
              "LMCB: the choice's binary case from the results database"
              + (f" ({lmcb_problem})" if lmcb_problem else "") + ".", "",
              "| choice | ns / particle-step | neighbours | ns / pair | x W3 | Table A.1 E (order) | LMCB case | "
              "LMCB time to t_end | LMCB µs / particle-step |", "|---|---|---|---|---|---|---|---|---|"]
    ch = bench.get("choices") or {}
    base = (ch.get("cubic-const-av") or {}).get("ns_per_particle_step")
    seen = set()
    for r in rows:
        if r["choice"] in seen:
            continue
        seen.add(r["choice"])
        b = ch.get(r["choice"]) or {}
        cost = b.get("ns_per_particle_step")
        bench_cell = (_fmt(cost, ".0f") if b.get("status") == "ok"
                      else f"{b.get('status', 'not run')}: {_short(b.get('error'), 60)}")
        if r["lmcb_case"] == "not run":
            lm = ["not run", "–", "–"]
        else:
            t = (f"{r['lmcb_wall_s']:.1f} s to t = {r['lmcb_t_end']:g} ({r['lmcb_profile']}, {r['lmcb_status']}, "
                 f"N = {r['lmcb_n_final']})")
            lm = [r["lmcb_case"], t, _fmt(r["lmcb_us_per_particle_step"], ".3g")]
        lines.append("| " + " | ".join([r["choice"], bench_cell, _fmt(b.get("neighbours_mean"), ".1f"),
                                         _fmt(b.get("ns_per_pair"), ".1f"), _fmt(_ratio(cost, base), ".2f"),
                                         f"{_fmt(r['tableA1_E'], '.3g')} ({_fmt(r['tableA1_order'], '.2f')})", *lm]) + " |")
    spacings = [float(x) for x in study["table_a1_spacings"]]
    lines += ["", "## Table A.1 error of each kernel (1D, over its support)", "",
              "| kernel | " + " | ".join(f"dx/h = {dx:g}" for dx in spacings) + " | order in h/dx |",
              "|---|" + "---|" * (len(spacings) + 1)]
    for k, e in a1.items():
        if math.isfinite(e["order"]):
            order = f"{e['order']:.2f}"
        else:
            order = "none: E is round-off (exactly 0)" if all(abs(v) < A1_ROUNDOFF for v in e["E"].values()) else "–"
        lines.append(f"| {KERNEL_LABELS.get(k, k)} ({k}) | " + " | ".join(_fmt(e['E'][dx], '.3e') for dx in spacings)
                     + f" | {order} |")
    lines += ["", "## The Werf / compact cost claim", "", verdict, ""]
    return "\n".join(lines)


def plot_pareto(study: dict, runs: list[dict], path) -> None:
    """Error against loop wall time to t_end, one panel per problem (its first metric), every
    (choice, resolution) a point, each choice's resolutions joined, the Pareto front marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    problems = [p for p in PROBLEMS if any(r["problem"] == p for r in runs)]
    fig, axes = plt.subplots(1, max(len(problems), 1), figsize=(5.2 * max(len(problems), 1), 4.6), squeeze=False)
    cmap = plt.get_cmap("tab20")  # the dark shades first, then the light ones
    colours = {cid: cmap((2 * i) % 20 + (2 * i // 20) % 2) for i, cid in enumerate(study["choices"])}
    for ax, problem in zip(axes[0], problems):
        metric = _metric_names(study, problem)[0]
        pts = [r for r in runs if r["problem"] == problem and r["status"] == "completed"
               and r["errors"].get(metric) is not None and (r.get("loop_s") or 0) > 0]
        for cid in dict.fromkeys(r["choice"] for r in pts):
            rs = sorted((r for r in pts if r["choice"] == cid), key=lambda r: r["resolution"])
            ax.plot([r["loop_s"] for r in rs], [r["errors"][metric] for r in rs], "o-", ms=4, lw=1,
                    color=colours[cid], label=cid)
        costs = [r["loop_s"] for r in pts]
        errs = [r["errors"][metric] for r in pts]
        mask = pareto_front(costs, errs)
        front = sorted((c, e) for c, e, m in zip(costs, errs, mask) if m)
        if front:
            ax.step([c for c, _ in front], [e for _, e in front], "k--", where="post", lw=1, label="Pareto front")
            ax.plot([c for c, _ in front], [e for _, e in front], "o", ms=9, mfc="none", mec="k")
        failed = sorted({r["choice"] for r in runs if r["problem"] == problem and r["status"] != "completed"})
        if failed:
            ax.text(0.02, 0.02, "not completed: " + ", ".join(failed), transform=ax.transAxes, fontsize=6, va="bottom")
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("loop wall time to t_end [s]")
        ax.set_ylabel(metric)
        ax.set_title(problem)
        ax.legend(fontsize=6, loc="upper right")
    fig.suptitle("Accuracy against cost (three resolutions per choice; circled: the Pareto front)", fontsize=10)
    fig.tight_layout()
    _save_figure(fig, Path(path))


def sedov_pairs(runs: list[dict], claim: dict) -> dict:
    """Werf's and each compact kernel's Sedov runs at their largest common resolution."""
    sedov = {(r["choice"], r["resolution"]): r for r in runs if r["problem"] == "sedov"}
    out = {}
    for cid in claim["compact"]:
        common = sorted({res for (c, res) in sedov if c == claim["werf"]} & {res for (c, res) in sedov if c == cid})
        if common:
            out[cid] = {"werf": sedov[(claim["werf"], common[-1])], "compact": sedov[(cid, common[-1])]}
    return out


def verdict_numbers(bench: dict, claim: dict) -> str:
    lines = ["| compact | Werf / compact per particle-step | per pair | neighbours | status |", "|---|---|---|---|---|"]
    for cid, r in werf_ratios(bench, claim).items():
        lines.append(f"| {cid} | {_fmt(r['per_particle_step'], '.2f')} | {_fmt(r['per_pair'], '.2f')} | "
                     f"{_fmt(r['neighbours'], '.2f')} | Werf {r['werf_status']}, compact {r['compact_status']} |")
    lo, hi = claim_band(claim)
    return "\n".join(lines) + (f"\n\nBand: {lo:.3g}-{hi:.3g} (paper {claim['ratio'][0]:g}-{claim['ratio'][1]:g}, "
                               f"scatter {claim.get('scatter', 0):g}).")


def _save_figure(fig, path: Path) -> None:
    import matplotlib.pyplot as plt

    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp-{os.getpid()}{path.suffix}")
    fig.savefig(tmp, dpi=110)
    os.replace(tmp, path)
    plt.close(fig)
