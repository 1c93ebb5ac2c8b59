"""The paper's claims C1–C14 (SPEC §11), each judged by a number.

Every claim has a metric computed from the per-case profile datasets (disc diagnostics at the
last snapshot, their time series) and the results database (cost), a threshold stated with its
reason, and a verdict: ``holds``, ``fails`` or ``inconclusive`` — the last when a case it needs is
missing, did not complete, has too few disc particles for the metric to mean anything
(``MIN_DISC_N``), or has a disc too coarse for its kernel: a Werf case whose particles are too
far apart to interact (``WERF_MIN_NEIGHBOURS``), a compact-kernel case with under half the
paper's neighbour count (``COMPACT_MIN_NEIGHBOURS``). The numbers behind each verdict go with it.

A claim's verdict is about the profile that was run: at ``quick`` the runs end at t = 20 instead
of the paper's 100, so a "holds" there says the trend is already present early in the run.
"""
from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

log = logging.getLogger("lmcb.claims")

MIN_DISC_N = 100        # fewer disc particles than this: percentiles and fits are noise
TIMING_SCATTER = 0.25   # shared 2-core machine: per-particle-step timings scatter by up to ~25 %


def _werf_min_neighbours() -> float:
    """Median neighbour count below which a Werf disc is not a fluid: (4 pi / 3) (S / 2)^3.

    Werf's pair weight falls as exp(-(r/h)^2): at a spacing of 2h neighbours interact with
    e^-4 ~ 2 % of the weight at r = h, and beyond it hardly at all, so the particles move
    ballistically and a claim comparing Werf with another kernel compares kernels that do not
    act. A uniform 3D distribution with spacing 2h has (4 pi / 3)(S h / 2h)^3 neighbours within
    the support S h (S = 4: 33.5). The quick profile's Werf discs have a median of 7 (a spacing
    of ~3.4 h: weights ~1e-5).
    """
    from lmcb.engine.kernels import KERNELS

    return 4.0 * math.pi / 3.0 * (KERNELS["erf"].support / 2.0) ** 3


WERF_MIN_NEIGHBOURS = _werf_min_neighbours()
#: Median disc neighbour count below which a compact-kernel case is not in the regime the paper
#: describes: half its lowest figure for the compact kernels' discs (12-15 at gamma = 1.1, claim
#: C14) [decision]. Below it the disc's pressure and viscous forces act on a few pairs per particle;
#: the quick profile's constant-h discs have a median of 1, and the paper profile's W3 disc
#: (cubic-const-av-g1.1-inviscid, SPEC's h = delta = 5e-3) a flat 4 from t = 18 to 43: a spacing
#: of ~2h, not the paper's ~1.3h, so its compact-kernel rows read inconclusive and C14 fails on
#: the compact count. Kept at 6 on purpose: lowering it would judge the paper's claims about its
#: discs on discs three times sparser than the paper's.
COMPACT_MIN_NEIGHBOURS = 6.0


@dataclass
class Verdict:
    claim_id: str
    claim: str
    metric: str
    value: float
    threshold: str
    verdict: str
    reason: str
    figures: tuple = ()
    details: dict = field(default_factory=dict)
    cases: tuple = ()


class CaseData:
    """The final diagnostics and cost of each case of one profile."""

    def __init__(self, results: Path, profile: str, db=None):
        self.dir = Path(results) / profile
        self.profile = profile
        self.db = db
        self._cache = {}

    def get(self, case: str):
        if case not in self._cache:
            path = self.dir / case / "profiles.nc"
            record_path = self.dir / case / "record.json"
            if not path.is_file() or not record_path.is_file():
                self._cache[case] = None
            else:
                with xr.open_dataset(path) as ds:
                    ds = ds.load()
                self._cache[case] = (ds, json.loads(record_path.read_text()))
        return self._cache[case]

    def problem(self, cases, resolved: bool = True) -> str | None:
        """Why these cases cannot judge a claim (None when they can).

        ``resolved``: also refuse Werf cases below ``WERF_MIN_NEIGHBOURS`` (off for the claim
        about the neighbour counts themselves, C14).
        """
        for case in cases:
            got = self.get(case)
            if got is None:
                return f"{case}: not run or not reduced at profile {self.profile}"
            ds, record = got
            if record["status"] != "completed":
                return f"{case}: {record['status']} at t = {record.get('t_reached') or 0:.3g} ({record.get('error')})"
            if final(ds, "disc_n") < MIN_DISC_N:
                return f"{case}: {final(ds, 'disc_n'):.0f} disc particles (< {MIN_DISC_N})"
            if resolved and self.under_resolved(case):
                return self.under_resolved(case)
        return None

    def measurable(self, cases) -> bool:
        """Whether every case completed with a disc (``problem`` resolution aside): a claim's metric is
        then computed and shown even while the resolution guard keeps its verdict inconclusive."""
        return self.problem(cases, resolved=False) is None

    def usable(self, cases) -> list:
        """The cases with a value to show (completed, reduced, a disc: ``problem`` of each alone,
        resolution aside): a claim judged case by case shows their values even while another case,
        or their own resolution, keeps it inconclusive — the number measured, and why it is not judged."""
        return [c for c in cases if self.problem([c], resolved=False) is None]

    def under_resolved(self, case) -> str | None:
        """Why a case's disc is too coarse to stand for its kernel, or None: a Werf disc below
        ``WERF_MIN_NEIGHBOURS``, a compact kernel's below ``COMPACT_MIN_NEIGHBOURS`` (median)."""
        ds, record = self.get(case)
        nn = final(ds, "nn_median")
        if record["config"]["physics"]["kernel"] == "erf":
            if nn < WERF_MIN_NEIGHBOURS:
                return (f"{case}: under-resolved, median {nn:.0f} neighbours (< {WERF_MIN_NEIGHBOURS:.1f}: "
                        "Werf particles farther apart than 2h barely interact)")
        elif nn < COMPACT_MIN_NEIGHBOURS:
            return (f"{case}: under-resolved, median {nn:.0f} neighbours (< {COMPACT_MIN_NEIGHBOURS:.0f}, half "
                    "the paper's 12 for compact kernels: the disc's forces act on a few pairs)")
        return None

    def value(self, case, name):
        return final(self.get(case)[0], name)

    def integration_note(self) -> str:
        """The cases read whose time integration changed on a resume (record.json's
        ``integration_changes``), and from when: a mixed run is said so beside its verdicts."""
        from lmcb.analysis.db import integration_changes

        notes = [note for case, got in sorted(self._cache.items()) if got is not None
                 for note in integration_changes(case, got[1])]
        return "; ".join(notes) + ("." if notes else "")

    def dataset(self, case):
        return self.get(case)[0]

    def cost(self, case) -> tuple[float, int]:
        """(wall seconds per particle-step without the start-up and compilation, particle-steps):
        from the database's row when there is one, else from the record."""
        from lmcb.analysis.db import DatabaseError, loop_cost

        run = self.get(case)[1]
        if self.db is not None:
            try:
                run = self.db.latest_run(case, self.profile) or run
            except DatabaseError as exc:  # the record holds the same numbers
                log.warning("%s: cost from record.json (database: %s)", case, exc)
        loop_s, steps = loop_cost(run)
        return (loop_s / steps if steps else math.nan), steps


def final(ds, name):
    v = ds[name].values
    return float(v[-1]) if v.size else math.nan


def _verdict(cid, claim, metric, value, threshold, ok, reason, figures=(), cases=(), details=None, problem=None):
    if problem is not None:
        return Verdict(cid, claim, metric, value, threshold, "inconclusive", problem, figures,
                       details or {}, tuple(cases))
    return Verdict(cid, claim, metric, value, threshold, "holds" if ok else "fails", reason, figures,
                   details or {}, tuple(cases))


def _ratio_claim(data, cid, claim, metric_name, pairs, threshold_text, test, reason, figures, value_name):
    """A claim judged on ratios numerator/denominator of one diagnostic over case pairs."""
    cases = [c for pair in pairs for c in pair]
    problem = data.problem(cases)
    ratios = {}
    if data.measurable(cases):
        for num, den in pairs:
            d = data.value(den, value_name)
            ratios[f"{num} / {den}"] = data.value(num, value_name) / d if d else math.nan
        if not all(np.isfinite(list(ratios.values()))):
            problem = problem or f"{value_name} is not defined for every case: {ratios}"
    worst = max(ratios.values(), key=lambda r: abs(math.log(r)) if r > 0 else math.inf) if ratios else math.nan
    ok = all(test(r) for r in ratios.values()) if ratios else False
    return _verdict(cid, claim, metric_name, worst, threshold_text, ok, reason, figures, cases,
                    {"ratios": ratios}, problem)


def evaluate(data: CaseData) -> list[Verdict]:
    """All fourteen claims for one profile."""
    g11, g101 = "g1.1-inviscid", "g1.01-inviscid"
    out = []
    out.append(_c1(data))
    pairs = [(f"erf-const-av-{g}", f"{k}-const-av-{g}") for g in (g11, g101) for k in ("cubic", "wendland_c2")]
    out.append(_ratio_claim(
        data, "C2", "Werf discs are thinner than W3/W1 ones (§3.1, Figs. 5, 8)",
        "angular thickness Werf / W3 and Werf / W1 (const h, av; largest over gamma = 1.1, 1.01)", pairs,
        "< 0.9", lambda r: r < 0.9, "thinner by at least 10 %, beyond the scatter of a 90th percentile of a few "
        "hundred particles", ("fig05", "fig08"), "disc_thickness"))
    out.append(_spreading_claim(data, pairs))
    out.append(_c4(data))
    cases = [f"cubic-const-av-{g11}", f"wendland_c2-const-av-{g11}"]
    problem = data.problem(cases)
    radii = {c: data.value(c, "disc_radius") for c in data.usable(cases)}
    worst = max(radii.values(), key=lambda r: abs(r - 0.3)) if radii else math.nan
    out.append(_verdict("C5", "non-viscous discs reach a tidal truncation radius of about 0.3 (§3.1)",
                        "disc radius (95th percentile of r_xy) of the gamma = 1.1 constant-h W3/W1 runs at t_end",
                        worst, "0.25 - 0.35", all(0.25 <= r <= 0.35 for r in radii.values()),
                        "'about 0.3' read as +-0.05 (the tidal radius of q = 1 is 0.3-0.35 d)", ("fig01", "fig08"),
                        cases, {"radii": radii}, problem))
    c6 = ["erf-const-eos_damping-refine-g1.667-ns2e-05", "erf-const-eos_damping-refine-g1.667-ns1e-05"]
    problem = data.problem(c6[:1]) or _completed(data, c6[1:])
    shown = data.measurable(c6[:1]) and _completed(data, c6[1:]) is None
    n2, n1 = (data.value(c6[0], "disc_n"), data.value(c6[1], "disc_n")) if shown else (math.nan, math.nan)
    ratio = n2 / n1 if n1 else math.inf
    out.append(_verdict("C6", "viscous gamma = 5/3: M = 1e-5 gives no significant disc, M = 2e-5 does (§4, Fig. 27)",
                        "disc N ratio M = 2e-5 / M = 1e-5", ratio, ">= 2", ratio >= 2,
                        "a significant disc holds at least twice the particles of an insignificant one",
                        ("fig27",), c6, {"disc_n": {c6[0]: n2, c6[1]: n1}}, problem))
    out.append(_c7(data))
    out.append(_range_claim(data, "C8", "eps(r_xy) follows S r^-3/2 with S of about 0.1-0.2 (Figs. 9, 23, 24, 32)",
                            "least-squares S of disc particles near z = 0", "s_fit", 0.08, 0.25,
                            "0.1-0.2 widened by half the spacing of the paper's S curves", ("fig09", "fig23"),
                            [f"cubic-const-av-{g11}", f"wendland_c2-const-av-{g11}", f"erf-const-av-refine-{g11}",
                             f"cubic-const-av-{g101}", f"wendland_c2-const-av-{g101}"]))
    out.append(_range_claim(data, "C9", "v(r_xy) is Keplerian inside r_xy of about 0.1-0.2 (Figs. 10, 25, 26, 33)",
                            "median |v / v_K - 1| for r_xy < 0.15", "kepler_deviation", 0.0, 0.1,
                            "within 10 % of Keplerian", ("fig10", "fig25"),
                            [f"cubic-const-av-{g11}", f"wendland_c2-const-av-{g11}", f"erf-const-av-refine-{g11}",
                             f"cubic-const-av-{g101}", f"wendland_c2-const-av-{g101}"]))
    out.append(_c10(data))
    out.append(_ratio_claim(
        data, "C11", "gamma = 1.01: ASPH discs are radially smaller than constant-h ones (§3.2, Fig. 11)",
        "disc radius ASPH / const (largest over W3, W1)",
        [(f"cubic-asph-av-{g101}", f"cubic-const-av-{g101}"), (f"wendland_c2-asph-av-{g101}", f"wendland_c2-const-av-{g101}")],
        "< 0.9", lambda r: r < 0.9, "smaller by at least 10 %", ("fig11",), "disc_radius"))
    out.append(_c12(data))
    out.append(_ratio_claim(
        data, "C13", "viscous gamma = 5/3 disc is about twice as thick as gamma = 1.1 and 1.01 (§4, Fig. 28)",
        "angular thickness gamma = 5/3 / gamma = 1.1 and / gamma = 1.01 (M = 2e-5)",
        [("erf-const-eos_damping-refine-g1.667-ns2e-05", "erf-const-eos_damping-refine-g1.1-ns2e-05"),
         ("erf-const-eos_damping-refine-g1.667-ns2e-05", "erf-const-eos_damping-refine-g1.01-ns2e-05")],
        "1.5 - 2.5", lambda r: 1.5 <= r <= 2.5, "'about twice' read as 2 +- 25 %", ("fig28",), "disc_thickness"))
    out.append(_c14(data))
    return out


def _completed(data, cases) -> str | None:
    """Why these cases are not usable when only their completion matters (a case whose point is
    that it forms no disc must not be inconclusive for having none)."""
    for c in cases:
        got = data.get(c)
        if got is None or got[1]["status"] != "completed":
            return data.problem([c])
    return None


def _c1(data):
    g = "g1.1-inviscid"
    const = [f"cubic-const-av-{g}", f"wendland_c2-const-av-{g}"]
    asph = [f"cubic-asph-av-{g}", f"wendland_c2-asph-av-{g}"]
    problem = data.problem(const) or _completed(data, asph)
    ratios = ({f"{a} / {c}": data.value(a, "disc_n") / data.value(c, "disc_n") for a, c in zip(asph, const)}
              if data.measurable(const) and _completed(data, asph) is None else {})
    worst = max(ratios.values()) if ratios else math.nan
    return _verdict("C1", "gamma = 1.1: ASPH with W3 or W1 forms no bound disc, constant h does (§3.1, Fig. 1)",
                    "disc N at t_end, ASPH / const (largest over W3, W1)", worst, "< 0.25",
                    bool(ratios) and worst < 0.25, "a quarter of the constant-h disc or less is 'no bound disc'",
                    ("fig01",), const + asph, {"ratios": ratios}, problem)


def _growth_rate(ds) -> float:
    """Slope of the disc radius over the second half of the run (least squares)."""
    t, r = ds["time"].values, ds["disc_radius"].values
    keep = (t >= t[-1] / 2) & np.isfinite(r)
    if keep.sum() < 3:
        return math.nan
    return float(np.polyfit(t[keep], r[keep], 1)[0])


def _spreading_claim(data, pairs):
    cases = [c for p in pairs for c in p]
    problem = data.problem(cases)
    rates = {c: _growth_rate(data.dataset(c)) for c in set(cases)} if data.measurable(cases) else {}
    diffs = {f"{a} - {b}": rates[a] - rates[b] for a, b in pairs} if rates else {}
    worst = max(diffs.values()) if diffs else math.nan
    return _verdict("C3", "Werf discs spread radially more slowly (§3.1, §5.2)",
                    "d(disc radius)/dt over the second half of the run, Werf minus W3/W1 (largest)", worst, "< 0",
                    worst < 0, "a slower spread is a smaller growth rate of the radius", ("fig08", "fig22"), cases,
                    {"growth_rates": rates, "differences": diffs}, problem)


def _c4(data):
    pairs = [("erf-const-eos_damping-refine-g1.1-inviscid", "erf-const-av-refine-g1.1-inviscid"),
             ("erf-const-eos_damping-refine-g1.01-inviscid", "erf-const-av-refine-g1.01-inviscid")]
    cases = [c for p in pairs for c in p]
    problem = data.problem(cases)
    ratios, drifts = {}, {}
    if data.measurable(cases):
        for damp, av in pairs:
            ratios[f"{damp} / {av}"] = data.value(damp, "disc_radius") / data.value(av, "disc_radius")
            ds = data.dataset(damp)
            t, peak = ds["time"].values, ds["torus_peak"].values
            last = (t >= t[-1] * 2 / 3) & np.isfinite(peak)
            drifts[damp] = float((peak[last].max() - peak[last].min()) / np.nanmedian(peak[last])) if last.any() else math.nan
    worst = max(ratios.values()) if ratios else math.nan
    ok = bool(ratios) and all(r < 0.9 for r in ratios.values()) and all(d <= 0.2 for d in drifts.values())
    return _verdict("C4", "EoS damping: a smaller disc whose toroidal density peak keeps its radius (§3.1-3.2, Figs. 8, 22)",
                    "disc radius eos_damping / av (largest), and the torus peak's range over the last third of the run",
                    worst, "radius ratio < 0.9 and peak range <= 20 % of its radius", ok,
                    "smaller by at least 10 %; 'keeps its radius' within two radial bins at r ~ 0.1", ("fig08", "fig22"),
                    cases, {"radius_ratios": ratios, "torus_peak_range": drifts}, problem)


MIN_PARTICLE_STEPS = 1_000_000  # less work than this is timed mostly by the interpreter, not the loops


def _c7(data):
    werf, w3 = "erf-const-av-g1.1-inviscid", "cubic-const-av-g1.1-inviscid"
    # Cost needs a completed run, not a disc; but a Werf whose neighbours barely interact costs what
    # its few pairs cost, not what the paper's Werf does.
    problem = _completed(data, (werf, w3)) or data.under_resolved(werf)
    costs = {c: data.cost(c) for c in (werf, w3)} if _completed(data, (werf, w3)) is None else {}
    for c, (_, steps) in costs.items():
        if steps < MIN_PARTICLE_STEPS:
            problem = problem or f"{c}: {steps} particle-steps (< {MIN_PARTICLE_STEPS:.0e}), too little work to time"
    ratio = costs[werf][0] / costs[w3][0] if costs else math.nan
    lo, hi = 4 * (1 - TIMING_SCATTER), 5 * (1 + TIMING_SCATTER)
    return _verdict("C7", "Werf costs 4-5x compact kernels at equal particle numbers (§5.1)",
                    "wall time per particle-step (loop only), Werf / W3 (gamma = 1.1, const h, av)", ratio,
                    f"{lo:g} - {hi:g}", lo <= ratio <= hi,
                    "the paper's 4-5x widened by the 25 % timing scatter of this machine", (), (werf, w3),
                    {"s_per_particle_step": {c: v[0] for c, v in costs.items()},
                     "particle_steps": {c: v[1] for c, v in costs.items()}}, problem)


def _range_claim(data, cid, claim, metric, name, lo, hi, reason, figures, cases):
    problem = data.problem(cases)
    values = {c: data.value(c, name) for c in data.usable(cases)}
    worst = max(values.values(), key=lambda v: max(lo - v, v - hi)) if values else math.nan
    ok = bool(values) and all(lo <= v <= hi for v in values.values())
    return _verdict(cid, claim, metric, worst, f"{lo:g} - {hi:g}", ok, reason, figures, cases, {"values": values}, problem)


def _c10(data):
    models = ["cubic-const-av", "wendland_c2-const-av", "erf-const-av", "erf-const-av-refine"]
    pairs = [(f"{m}-g1.1-inviscid", f"{m}-g1.01-inviscid") for m in models]
    cases = [c for p in pairs for c in p]
    problem = data.problem(cases)
    ratios = {}
    if data.measurable(cases):
        from lmcb.analysis.tables import mean_rates
        for a, b in pairs:
            ra, rb = mean_rates(data.dataset(a))["accreted_per_t"], mean_rates(data.dataset(b))["accreted_per_t"]
            ratios[f"{a} / {b}"] = ra / rb if rb else math.inf
    worst = min(ratios.values()) if ratios else math.nan
    return _verdict("C10", "higher gamma gives higher accretion rates (§5.2, Figs. 34-35)",
                    "mean accretion rate (last third) gamma = 1.1 / gamma = 1.01, same model (smallest)", worst, "> 1",
                    bool(ratios) and worst > 1, "every model accretes faster at the higher gamma", ("fig34", "fig35"),
                    cases, {"ratios": ratios}, problem)


def _c12(data):
    rows = {}
    cases = []
    for k in ("cubic", "wendland_c2"):
        base = f"{k}-asph-av-g1.01-inviscid"
        for sw in ("av_balsara", "av_mm"):
            cases += [base, f"{k}-asph-{sw}-g1.01-inviscid"]
    problem = data.problem(cases)
    if data.measurable(cases):
        for k in ("cubic", "wendland_c2"):
            base = f"{k}-asph-av-g1.01-inviscid"
            for sw in ("av_balsara", "av_mm"):
                c = f"{k}-asph-{sw}-g1.01-inviscid"
                for q in ("disc_n", "disc_radius"):
                    rows[f"{c} {q}"] = data.value(c, q) / data.value(base, q) - 1
    worst = max(rows.values(), key=abs) if rows else math.nan
    return _verdict("C12", "Balsara and Morris-Monaghan switches change ASPH discs little (§3.2, Fig. 15)",
                    "relative change of disc N and radius against plain av (largest)", worst, "|change| <= 0.2",
                    bool(rows) and all(abs(v) <= 0.2 for v in rows.values()), "SPEC §11's 20 %", ("fig15",),
                    sorted(set(cases)), {"changes": rows}, problem)


def _c14(data):
    groups = {"erf": (["erf-const-av-refine-g1.1-inviscid", "erf-const-av-refine-g1.01-inviscid"], 100, math.inf),
              "compact g1.1": (["cubic-const-av-g1.1-inviscid", "wendland_c2-const-av-g1.1-inviscid"], 12 * 0.7, 15 * 1.3),
              "compact g1.01": (["cubic-const-av-g1.01-inviscid", "wendland_c2-const-av-g1.01-inviscid"], 25 * 0.7, 30 * 1.3)}
    cases = [c for cs, _, _ in groups.values() for c in cs]
    problem = data.problem(cases, resolved=False)  # the neighbour counts are this claim's metric
    values, ok = {}, True
    if problem is None:
        for cs, lo, hi in groups.values():
            for c in cs:
                values[c] = data.value(c, "nn_median")
                ok &= lo <= values[c] <= hi
    return _verdict("C14", "Werf integrates over hundreds-thousands of neighbours; compact kernels 12-15 (gamma = 1.1) "
                    "and 25-30 (gamma = 1.01) at constant h (Figs. 4, 17)",
                    "median neighbour count of disc particles (smallest Werf value)",
                    min((values[c] for c in groups["erf"][0]), default=math.nan) if values else math.nan,
                    "Werf >= 100; compact within the paper's ranges +-30 %", bool(values) and ok,
                    "+-30 %: the paper reads its ranges off histograms", ("fig04", "fig17"), cases,
                    {"nn_median": values}, problem)


def claims_frame(verdicts) -> pd.DataFrame:
    return pd.DataFrame([{"claim": v.claim_id, "verdict": v.verdict, "metric": v.metric, "value": v.value,
                          "threshold": v.threshold, "reason": v.reason, "figures": ", ".join(v.figures),
                          "statement": v.claim} for v in verdicts])


def write_claims(verdicts, out_dir, profile: str, figures_dir=None, provenance: str = "") -> pd.DataFrame:
    """claims.csv, claims.md and claims.html (with the figure each claim rests on); ``provenance``
    (e.g. ``CaseData.integration_note()``) is added to the note under the table."""
    import base64
    import html

    from lmcb.analysis.tables import write_table

    out_dir = Path(out_dir)
    df = claims_frame(verdicts)
    counts = df["verdict"].value_counts().to_dict()
    note = (f"Profile `{profile}`. " + ", ".join(f"{n} {k}" for k, n in sorted(counts.items())) +
            f". Inconclusive: a case missing or not completed, fewer than {MIN_DISC_N} disc particles, or a case "
            f"under-resolved (median neighbours < {WERF_MIN_NEIGHBOURS:.1f} for Werf, spacing > 2h; < "
            f"{COMPACT_MIN_NEIGHBOURS:.0f} for a compact kernel); an under-resolved claim still shows the value "
            "its cases give."
            + (f" {provenance}" if provenance else ""))
    write_table(df, out_dir / "claims.csv", out_dir / "claims.md", "The paper's claims (SPEC §11)", note)
    parts = [f"<h1>The paper's claims, profile {html.escape(profile)}</h1><p>{html.escape(note)}</p>"]
    for v in verdicts:
        colour = {"holds": "#2a2", "fails": "#c22", "inconclusive": "#888"}[v.verdict]
        parts.append(f"<h2>{v.claim_id}: <span style='color:{colour}'>{v.verdict}</span></h2>"
                     f"<p>{html.escape(v.claim)}</p><p><b>{html.escape(v.metric)}</b> = {v.value:.4g} "
                     f"(threshold {html.escape(v.threshold)}: {html.escape(v.reason)})</p>"
                     f"<pre>{html.escape(json.dumps(v.details, indent=1, default=str))}</pre>")
        for fig in v.figures:
            png = Path(figures_dir or out_dir.parent / "figures") / f"{fig}.png"
            if png.is_file():
                data = base64.b64encode(png.read_bytes()).decode()
                parts.append(f"<img style='max-width:100%' alt='{fig}' src='data:image/png;base64,{data}'>")
    page = f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>Claims {profile}</title></head><body>{''.join(parts)}</body></html>\n"
    tmp = out_dir / "claims.html.tmp"
    tmp.write_text(page)
    tmp.replace(out_dir / "claims.html")
    return df


def record(verdicts, db, profile: str) -> int:
    """Store the verdicts in the results database, anchored to the run of each claim's first case
    (so each code version keeps its own verdicts: its runs have their own ids)."""
    n = 0
    for v in verdicts:
        anchor = None
        for case in v.cases:
            run = db.latest_run(case, profile)
            if run:
                anchor = run["run_id"]
                break
        row = {"claim_id": v.claim_id, "verdict": v.verdict, "metric": v.metric,
               "value": v.value if np.isfinite(v.value) else None,
               "threshold": None, "details": {"threshold": v.threshold, "reason": v.reason, "cases": list(v.cases),
                                              **{k: _jsonable(x) for k, x in v.details.items()}}}
        n += db.record_claims(anchor, [row], profile=profile)
    return n


def _jsonable(x):
    return json.loads(json.dumps(x, default=lambda o: None if isinstance(o, float) and not np.isfinite(o) else str(o)))
