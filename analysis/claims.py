"""The paper's claims C1–C14 (SPEC §11), each judged by a number.

The claims are data: ``experiments/claims.yaml`` gives each its statement, cases, thresholds and
reason, and names its metric, a function of this module registered by name (``@metric("ratio")``,
``METRICS``); a new claim is an entry there, plus a metric when none of these measures it.

Every claim has a metric computed from the per-case profile datasets (disc diagnostics at the
last snapshot, their time series) and the results database (cost), a threshold stated with its
reason, and a verdict: ``holds``, ``fails`` or ``inconclusive`` — the last when a case it needs is
missing, did not complete, has too few disc particles for the metric to mean anything
(``MIN_DISC_N``), or has a disc too coarse for its kernel: a Werf case whose particles are too
far apart to interact (``WERF_MIN_NEIGHBOURS``), a compact-kernel case with under half the
paper's neighbour count (``COMPACT_MIN_NEIGHBOURS``), or discs not yet settled: the same claim
judged on the runs cut at ``SETTLED_AT`` of their length gives the other verdict
(``settled_verdict``). The numbers behind each verdict go with it.

A claim's verdict is about the profile that was run: at ``quick`` the runs end at t = 20 instead
of the paper's 100, so a "holds" there says the trend is already present early in the run.
"""
from __future__ import annotations

import json
import logging
import math
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from lmcb.analysis.reduce import torus_peak
# Above this energy-budget error a case is not judged: the run made or lost more energy than it was
# given, and said so itself (time-step errors stay well below it, the quick records 0.005-0.5; the
# refinements' non-conservative pair forces do not: docs/physics.md, 2.7 on the quick refined disc).
from lmcb.engine.health import ENERGY_BUDGET_MAX

log = logging.getLogger("lmcb.claims")

MIN_DISC_N = 100        # fewer disc particles than this: percentiles and fits are noise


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
#: The maturity check's earlier look, as a fraction of each run (the last quarter being the span over
#: which ``settling`` reports the discs' change): a verdict that is the other one there is not settled.
SETTLED_AT = 0.75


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

    def problem(self, cases, resolved: bool = True, judged: bool = True) -> str | None:
        """Why these cases cannot judge a claim (None when they can).

        ``resolved``: also refuse discs below the neighbour guards (``under_resolved``; off for the
        claim about the neighbour counts themselves, C14). ``judged``: also refuse a case whose energy
        budget is off by more than ``ENERGY_BUDGET_MAX`` and, with ``resolved``, an under-resolved one
        (off to ask only whether a case has a value to show).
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
            if judged and self.unbalanced(case):
                return self.unbalanced(case)
            if judged and resolved and self.under_resolved(case):
                return self.under_resolved(case)
        return None

    def measurable(self, cases) -> bool:
        """Whether every case completed with a disc (``problem`` resolution aside): a claim's metric is
        then computed and shown even while the resolution guard keeps its verdict inconclusive."""
        return self.problem(cases, judged=False) is None

    def usable(self, cases) -> list:
        """The cases with a value to show (completed, reduced, a disc: ``problem`` of each alone,
        resolution aside): a claim judged case by case shows their values even while another case,
        or their own resolution, keeps it inconclusive — the number measured, and why it is not judged."""
        return [c for c in cases if self.problem([c], judged=False) is None]

    def unbalanced(self, case) -> str | None:
        """Why a case's energy budget disqualifies it (above ``ENERGY_BUDGET_MAX``), or None."""
        error = (self.get(case)[1].get("health") or {}).get("energy_error")
        if error is not None and error > ENERGY_BUDGET_MAX:
            return (f"{case}: energy budget off by {error:.2g} x the injected energy (> {ENERGY_BUDGET_MAX:g}: "
                    "the run made the energy it holds)")
        return None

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


class EarlierData(CaseData):
    """The cases of ``data`` as they were at ``fraction`` of their runs: each dataset cut at that
    time (the snapshots' and the rates' time axes), the records unchanged."""

    def __init__(self, data: CaseData, fraction: float):
        super().__init__(data.dir.parent, data.profile, data.db)
        self._base, self.fraction = data, fraction

    def get(self, case: str):
        if case not in self._cache:
            got = self._base.get(case)
            self._cache[case] = None if got is None else (_cut(got[0], self.fraction), got[1])
        return self._cache[case]


def _cut(ds, fraction):
    t = ds["time"].values
    if t.size < 2:
        return ds
    end = t[0] + fraction * (t[-1] - t[0]) + 1e-9 * max(abs(t[-1]), 1.0)
    ds = ds.isel(time=t <= end)
    return ds.isel(rate_time=ds["rate_time"].values <= end) if "rate_time" in ds.dims else ds


def settled_verdict(now: Verdict, before: Verdict, fraction: float = SETTLED_AT) -> Verdict:
    """``now``, or inconclusive when the claim judged on the runs cut at ``fraction`` of their length
    (``before``) gave the other verdict: the discs are still changing what the claim is about, so the
    verdict of the run's end is a moment of a transient, not the steady disc the paper describes."""
    judged = ("holds", "fails")
    if now.verdict in judged and before.verdict in judged and before.verdict != now.verdict:
        return replace(now, verdict="inconclusive",
                       reason=f"not settled: {before.verdict} ({before.value:.3g}) at {fraction:g} of the run, "
                              f"{now.verdict} ({now.value:.3g}) at its end")
    return now


def settling(data: CaseData, cases) -> str:
    """How much the claim's discs still changed over the last quarter of their runs: the case whose
    R95 changed most, its relative change of R95 and of disc N (a disc that still contracts or fills
    is judged before its steady state, which the paper's t = 100 figures show). Empty without data."""
    worst = None
    for case in cases:
        got = data.get(case)
        if got is None or got[0]["disc_radius"].size < 4:
            continue
        ds = got[0]
        t = ds["time"].values
        first = ds.sel(time=t[-1] - (t[-1] - t[0]) / 4, method="nearest")
        last = ds.isel(time=-1)
        dr = float(last["disc_radius"] / first["disc_radius"] - 1)
        dn = float(last["disc_n"] / first["disc_n"] - 1) if float(first["disc_n"]) else math.nan
        if math.isfinite(dr) and (worst is None or abs(dr) > abs(worst[1])):
            worst = (case, dr, dn, float(first["time"]), float(last["time"]))
    if worst is None:
        return ""
    case, dr, dn, t0, t1 = worst
    return f"R95 {dr:+.0%}, N {dn:+.0%} over t = {t0:g}-{t1:g} ({case})"


def final(ds, name):
    v = ds[name].values
    return float(v[-1]) if v.size else math.nan


def _verdict(cid, claim, metric, value, threshold, ok, reason, figures=(), cases=(), details=None, problem=None):
    if problem is not None:
        return Verdict(cid, claim, metric, value, threshold, "inconclusive", problem, figures,
                       details or {}, tuple(cases))
    return Verdict(cid, claim, metric, value, threshold, "holds" if ok else "fails", reason, figures,
                   details or {}, tuple(cases))


# -- the claims file and the metrics it names ------------------------------------------------------
#: The metrics a claim may name (``metric:`` in experiments/claims.yaml): name -> function(data, claim) -> Verdict.
METRICS: dict = {}
#: Keys every claim has; the rest are its metric's own.
CLAIM_KEYS = ("statement", "metric", "measures", "reason", "figures")


class ClaimsError(ValueError):
    """A claims file that cannot be used (the message names the claim and the key)."""


def metric(name: str):
    """Register a metric under ``name``: ``@metric("ratio") def ratio(data, claim) -> Verdict``."""

    def register(fn):
        METRICS[name] = fn
        return fn

    return register


#: A range claim's value to show (``in_range``).
RANGE_WORST = ("outside", "from_centre", "largest")


def load_claims(path) -> dict:
    """The claims of ``path`` (experiments/claims.yaml), in file order: ``{claim id: entry}``.

    Checked: every claim has the common keys, names a registered metric (and a known ``worst``), and
    every case it names reads as a case id.
    """
    import yaml

    from lmcb.caseid import CaseIdError, parse

    path = Path(path)
    try:
        raw = yaml.safe_load(path.read_text())
    except (OSError, yaml.YAMLError) as exc:
        raise ClaimsError(f"claims file {path}: {exc}") from None
    if not isinstance(raw, dict) or not raw:
        raise ClaimsError(f"claims file {path}: expected a mapping of claim ids")
    out = {}
    for cid, entry in raw.items():
        if not isinstance(entry, dict):
            raise ClaimsError(f"{path}: claim {cid}: expected a mapping")
        missing = [k for k in CLAIM_KEYS if k not in entry]
        if missing:
            raise ClaimsError(f"{path}: claim {cid}: missing {', '.join(missing)}")
        if entry["metric"] not in METRICS:
            raise ClaimsError(f"{path}: claim {cid}: metric {entry['metric']!r} is not registered; "
                              f"allowed: {', '.join(sorted(METRICS))}")
        if entry.get("worst", "outside") not in RANGE_WORST:
            raise ClaimsError(f"{path}: claim {cid}: worst {entry['worst']!r}; allowed: {', '.join(RANGE_WORST)}")
        for case in _named_cases(entry):
            try:
                parse(case)
            except CaseIdError as exc:
                raise ClaimsError(f"{path}: claim {cid}: {exc}") from None
        out[str(cid)] = {**entry, "id": str(cid), "figures": tuple(entry["figures"] or ())}
    return out


def _named_cases(entry: dict) -> list[str]:
    cases = [c for pair in entry.get("pairs", ()) for c in pair] + list(entry.get("cases", ()))
    cases += [entry[k] for k in ("disc", "no_disc", "numerator", "denominator") if k in entry]
    cases += [c for g in (entry.get("groups") or {}).values() for c in g["cases"]]
    return cases


def evaluate(data: CaseData, claims: dict) -> list[Verdict]:
    """Every claim of ``claims`` (:func:`load_claims`) for one profile, in order, each checked for
    maturity (``settled_verdict``) against the same claim at ``SETTLED_AT`` of the runs."""
    earlier = EarlierData(data, SETTLED_AT)
    return [settled_verdict(METRICS[claim["metric"]](data, claim), METRICS[claim["metric"]](earlier, claim))
            for claim in claims.values()]


def _judge(data, claim, value, threshold, ok, cases=(), details=None, problem=None) -> Verdict:
    return _verdict(claim["id"], claim["statement"], claim["measures"], value, threshold, ok, claim["reason"],
                    claim["figures"], cases, details, problem)


def _bound(claim) -> tuple[str, object, object]:
    """The threshold text, test and margin of a claim's ``below: x`` or ``range: [lo, hi]``; the
    margin is how far a value lies beyond the threshold (> 0: it fails; the largest decides)."""
    if "below" in claim:
        x = claim["below"]
        return f"< {x:g}", lambda r: r < x, lambda r: r - x
    lo, hi = claim["range"]
    return f"{lo:g} - {hi:g}", lambda r: lo <= r <= hi, lambda r: max(lo - r, r - hi)


def _completed(data, cases) -> str | None:
    """Why these cases are not usable when only their completion matters (a case whose point is
    that it forms no disc must not be inconclusive for having none)."""
    for c in cases:
        got = data.get(c)
        if got is None or got[1]["status"] != "completed":
            return data.problem([c])
    return None


@metric("ratio")
def ratio(data, claim) -> Verdict:
    """Ratios numerator / denominator of one diagnostic over case pairs; the one that decides shown
    (the farthest beyond the threshold, or, when all pass, the nearest to it)."""
    pairs, value_name = claim["pairs"], claim["quantity"]
    threshold_text, test, margin = _bound(claim)
    cases = [c for pair in pairs for c in pair]
    problem = data.problem(cases)
    ratios = {}
    if data.measurable(cases):
        for num, den in pairs:
            d = data.value(den, value_name)
            ratios[f"{num} / {den}"] = data.value(num, value_name) / d if d else math.nan
        if not all(np.isfinite(list(ratios.values()))):
            problem = problem or f"{value_name} is not defined for every case: {ratios}"
    worst = max(ratios.values(), key=lambda r: margin(r) if np.isfinite(r) else math.inf) if ratios else math.nan
    ok = all(test(r) for r in ratios.values()) if ratios else False
    return _judge(data, claim, worst, threshold_text, ok, cases, {"ratios": ratios}, problem)


@metric("disc_fraction")
def disc_fraction(data, claim) -> Verdict:
    """disc_n of each numerator over its denominator; a numerator need only have completed."""
    asph = [num for num, _ in claim["pairs"]]
    const = [den for _, den in claim["pairs"]]
    below = claim["below"]
    problem = data.problem(const) or _completed(data, asph)
    ratios = ({f"{a} / {c}": data.value(a, "disc_n") / data.value(c, "disc_n") for a, c in zip(asph, const)}
              if data.measurable(const) and _completed(data, asph) is None else {})
    worst = max(ratios.values()) if ratios else math.nan
    return _judge(data, claim, worst, f"< {below:g}", bool(ratios) and worst < below, const + asph,
                  {"ratios": ratios}, problem)


def _growth_rate(ds) -> float:
    """Slope of the disc radius over the second half of the run (least squares)."""
    t, r = ds["time"].values, ds["disc_radius"].values
    keep = (t >= t[-1] / 2) & np.isfinite(r)
    if keep.sum() < 3:
        return math.nan
    return float(np.polyfit(t[keep], r[keep], 1)[0])


@metric("spreading")
def spreading(data, claim) -> Verdict:
    """Growth rate of the disc radius of a minus that of b, over pairs [a, b]; the largest shown."""
    pairs = claim["pairs"]
    below = claim["below"]
    cases = [c for p in pairs for c in p]
    problem = data.problem(cases)
    # dict.fromkeys, not set: the details keep one order from run to run (a set's follows PYTHONHASHSEED)
    rates = {c: _growth_rate(data.dataset(c)) for c in dict.fromkeys(cases)} if data.measurable(cases) else {}
    short = [c for c, r in rates.items() if not math.isfinite(r)]
    if short:
        problem = problem or f"{short[0]}: fewer than 3 snapshots with a disc radius in the second half of the run"
    diffs = {f"{a} - {b}": rates[a] - rates[b] for a, b in pairs} if rates else {}
    worst = max(diffs.values()) if diffs else math.nan
    return _judge(data, claim, worst, f"< {below:g}", worst < below, cases,
                  {"growth_rates": rates, "differences": diffs}, problem)


@metric("eos_damping")
def eos_damping(data, claim) -> Verdict:
    """Disc radius of each damped case over its av case, and the torus peak's range over the last
    third of the damped run, relative to its median."""
    pairs = claim["pairs"]
    below, max_range = claim["below"], claim["max_peak_range"]
    cases = [c for p in pairs for c in p]
    problem = data.problem(cases)
    ratios, drifts = {}, {}
    if data.measurable(cases):
        for damp, av in pairs:
            ratios[f"{damp} / {av}"] = data.value(damp, "disc_radius") / data.value(av, "disc_radius")
            ds = data.dataset(damp)
            t, peak = ds["time"].values, torus_peak(ds)
            last = (t >= t[-1] * 2 / 3) & np.isfinite(peak)
            drifts[damp] = float((peak[last].max() - peak[last].min()) / np.nanmedian(peak[last])) if last.any() else math.nan
    worst = max(ratios.values()) if ratios else math.nan
    ok = bool(ratios) and all(r < below for r in ratios.values()) and all(d <= max_range for d in drifts.values())
    return _judge(data, claim, worst, claim["threshold"], ok, cases,
                  {"radius_ratios": ratios, "torus_peak_range": drifts}, problem)


@metric("disc_ratio")
def disc_ratio(data, claim) -> Verdict:
    """disc_n of the ``disc`` case over the ``no_disc`` one, which need only have completed."""
    c6 = [claim["disc"], claim["no_disc"]]
    at_least = claim["at_least"]
    problem = data.problem(c6[:1]) or _completed(data, c6[1:])
    shown = data.measurable(c6[:1]) and _completed(data, c6[1:]) is None
    n2, n1 = (data.value(c6[0], "disc_n"), data.value(c6[1], "disc_n")) if shown else (math.nan, math.nan)
    ratio = n2 / n1 if n1 else math.inf
    return _judge(data, claim, ratio, f">= {at_least:g}", ratio >= at_least, c6, {"disc_n": {c6[0]: n2, c6[1]: n1}},
                  problem)


@metric("cost_ratio")
def cost_ratio(data, claim) -> Verdict:
    """Wall time per particle-step (loop only), numerator / denominator, within the paper's ratio
    widened by the timing scatter."""
    werf, w3 = claim["numerator"], claim["denominator"]
    # Cost needs a completed run, not a disc; but a Werf whose neighbours barely interact costs what
    # its few pairs cost, not what the paper's Werf does.
    problem = _completed(data, (werf, w3)) or data.under_resolved(werf)
    costs = {c: data.cost(c) for c in (werf, w3)} if _completed(data, (werf, w3)) is None else {}
    for c, (_, steps) in costs.items():
        if steps < claim["min_particle_steps"]:
            problem = problem or (f"{c}: {steps} particle-steps (< {claim['min_particle_steps']:.0e}), "
                                  "too little work to time")
    ratio = costs[werf][0] / costs[w3][0] if costs else math.nan
    scatter = claim["scatter"]
    lo, hi = claim["ratio"][0] * (1 - scatter), claim["ratio"][1] * (1 + scatter)
    return _judge(data, claim, ratio, f"{lo:g} - {hi:g}", lo <= ratio <= hi, (werf, w3),
                  {"s_per_particle_step": {c: v[0] for c, v in costs.items()},
                   "particle_steps": {c: v[1] for c, v in costs.items()}}, problem)


@metric("range")
def in_range(data, claim) -> Verdict:
    """Each case's diagnostic within [lo, hi]; the value farthest outside the band shown (or, with
    ``worst: from_centre``, the one farthest from its centre; ``worst: largest``, the largest, for a
    deviation whose band starts at its ideal value 0, where "nearest an edge" would show the best)."""
    cases, name = claim["cases"], claim["quantity"]
    lo, hi = claim["range"]
    problem = data.problem(cases)
    values = {c: data.value(c, name) for c in data.usable(cases)}
    if claim.get("worst", "outside") == "from_centre":
        centre = (lo + hi) / 2
        worst = max(values.values(), key=lambda v: abs(v - centre)) if values else math.nan
    elif claim.get("worst") == "largest":
        worst = max(values.values()) if values else math.nan
    else:
        worst = max(values.values(), key=lambda v: max(lo - v, v - hi)) if values else math.nan
    ok = bool(values) and all(lo <= v <= hi for v in values.values())
    return _judge(data, claim, worst, f"{lo:g} - {hi:g}", ok, cases, {claim.get("details", "values"): values}, problem)


@metric("rate_ratio")
def rate_ratio(data, claim) -> Verdict:
    """Mean accretion rate (last third) of a over b, over pairs [a, b]; the smallest shown."""
    pairs, above = claim["pairs"], claim["above"]
    cases = [c for p in pairs for c in p]
    problem = data.problem(cases)
    ratios = {}
    if data.measurable(cases):
        from lmcb.analysis.tables import mean_rates
        for a, b in pairs:
            ra, rb = mean_rates(data.dataset(a))["accreted_per_t"], mean_rates(data.dataset(b))["accreted_per_t"]
            ratios[f"{a} / {b}"] = ra / rb if rb else math.inf
    worst = min(ratios.values()) if ratios else math.nan
    return _judge(data, claim, worst, f"> {above:g}", bool(ratios) and worst > above, cases, {"ratios": ratios},
                  problem)


@metric("relative_change")
def relative_change(data, claim) -> Verdict:
    """Relative change of each quantity of a switch case against its base case; the largest shown."""
    pairs, quantities, max_change = claim["pairs"], claim["quantities"], claim["max_change"]
    rows = {}
    cases = []
    for switch, base in pairs:
        cases += [base, switch]
    problem = data.problem(cases)
    if data.measurable(cases):
        for switch, base in pairs:
            for q in quantities:
                rows[f"{switch} {q}"] = data.value(switch, q) / data.value(base, q) - 1
    worst = max(rows.values(), key=abs) if rows else math.nan
    return _judge(data, claim, worst, f"|change| <= {max_change:g}",
                  bool(rows) and all(abs(v) <= max_change for v in rows.values()), sorted(set(cases)),
                  {"changes": rows}, problem)


@metric("neighbour_counts")
def neighbour_counts(data, claim) -> Verdict:
    """Median disc neighbour count of every case of each group within the group's range (widened
    by its tolerance); the smallest value of group ``value_of`` shown."""
    groups = {}
    for name, g in claim["groups"].items():
        tol = g.get("tolerance", 0.0)
        lo = g["range"][0] * (1 - tol) if tol else g["range"][0]
        hi = g["range"][1] * (1 + tol) if len(g["range"]) > 1 else math.inf
        groups[name] = (list(g["cases"]), lo, hi)
    cases = [c for cs, _, _ in groups.values() for c in cs]
    problem = data.problem(cases, resolved=False)  # the neighbour counts are this claim's metric
    values, ok = {}, True
    if problem is None:
        for cs, lo, hi in groups.values():
            for c in cs:
                values[c] = data.value(c, "nn_median")
                ok &= lo <= values[c] <= hi
    shown = groups[claim["value_of"]][0]
    return _judge(data, claim, min((values[c] for c in shown), default=math.nan) if values else math.nan,
                  claim["threshold"], bool(values) and ok, cases, {"nn_median": values}, problem)


def claims_frame(verdicts, judged_at=None, settled=None) -> pd.DataFrame:
    """One row per verdict; ``judged_at`` ({claim id: [profile, ...]}) adds the profiles whose case
    selection holds every case the claim needs, ``settled`` ({claim id: text}, :func:`settling`) how
    much its discs still changed at the end."""
    rows = [{"claim": v.claim_id, "verdict": v.verdict, "metric": v.metric, "value": v.value,
             "threshold": v.threshold, "reason": v.reason, "figures": ", ".join(v.figures),
             "statement": v.claim} for v in verdicts]
    for row in rows:
        if judged_at is not None:
            row["profiles"] = ", ".join(judged_at.get(row["claim"], ()))
        if settled is not None:
            row["disc_change"] = settled.get(row["claim"], "")
    return pd.DataFrame(rows)


def profiles_judging(claims: dict, selections: dict) -> dict:
    """{claim id: the profiles whose selection ({profile: [case ids]}) holds all of the claim's cases}."""
    return {cid: [p for p, cases in selections.items() if set(_named_cases(entry)) <= set(cases)]
            for cid, entry in claims.items()}


def write_claims(verdicts, out_dir, profile: str, figures_dir=None, provenance: str = "",
                 judged_at=None, settled=None) -> pd.DataFrame:
    """claims.csv, claims.md and claims.html (with the figure each claim rests on); ``provenance``
    (e.g. ``CaseData.integration_note()``) is added to the note under the table; ``judged_at``
    (``profiles_judging``) names the profiles that run every case of each claim."""
    import base64
    import html

    from lmcb.analysis.tables import write_table

    out_dir = Path(out_dir)
    df = claims_frame(verdicts, judged_at, settled)
    counts = df["verdict"].value_counts().to_dict()
    note = (f"Profile `{profile}`. " + ", ".join(f"{n} {k}" for k, n in sorted(counts.items())) +
            f". Inconclusive: a case missing or not completed, fewer than {MIN_DISC_N} disc particles, an energy "
            f"budget off by more than {ENERGY_BUDGET_MAX:g} x the injected energy, or a case under-resolved (median "
            f"neighbours < {WERF_MIN_NEIGHBOURS:.1f} for Werf, spacing > 2h; < {COMPACT_MIN_NEIGHBOURS:.0f} for a "
            "compact kernel); such a claim still shows the value its cases give."
            + (" disc_change: the largest change of a claim's disc radius R95 (and its disc N) over the last "
               "quarter of the run, a disc still settling." if settled is not None else "")
            + (f" {provenance}" if provenance else ""))
    write_table(df, out_dir / "claims.csv", out_dir / "claims.md", "The paper's claims (SPEC §11)", note,
                html=False)  # claims.html is the page below, with the figures
    parts = [f"<h1>The paper's claims, profile {html.escape(profile)}</h1><p>{html.escape(note)}</p>"]
    for v in verdicts:
        colour = {"holds": "#2a2", "fails": "#c22", "inconclusive": "#888"}[v.verdict]
        parts.append(f"<h2>{v.claim_id}: <span style='color:{colour}'>{v.verdict}</span></h2>"
                     f"<p>{html.escape(v.claim)}</p><p><b>{html.escape(v.metric)}</b> = {v.value:.4g} "
                     f"(threshold {html.escape(v.threshold)}: {html.escape(v.reason)})</p>"
                     + (f"<p>Still changing at the end: {html.escape(settled[v.claim_id])}</p>"
                        if settled and settled.get(v.claim_id) else "") +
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
