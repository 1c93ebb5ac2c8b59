"""The stream calibration's table: each reading of the paper's set-up beside the paper's numbers.

``experiments/calibration.yaml`` (read by ``lmcb.study.calibration``) names the readings, the
cases each runs and the targets (a diagnostic of a case's last snapshot and the paper's range for
it, with the sentence it comes from). This module turns the reduced runs into the table: one row
per reading and target, the value beside the paper's range, and per reading how many targets it
meets and how far it lies from the rest (in units of each range's width), so that the closest
reading is named even when none meets every target.
"""
from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

from lmcb.analysis.reduce import torus_peak
from lmcb.analysis.tables import mean_rates, write_table

# -- metrics ------------------------------------------------------------------------------------
#: Disc diagnostics of analysis.reduce, read at the last snapshot.
DIAGNOSTICS = ("n_total", "disc_n", "disc_radius", "disc_thickness", "torus_peak", "kepler_deviation", "s_fit",
               "nn_median")


def _final(ds: xr.Dataset, name: str) -> float:
    v = ds[name].values
    return float(v[-1]) if v.size else math.nan


def _final_ratio(ds, versus, name):
    """``name`` of ``ds`` over that of ``versus`` at the last time both reached (a run stopped early is
    compared with the other at its own end)."""
    if not (ds.time.size and versus.time.size):
        return math.nan
    t = min(float(ds.time[-1]), float(versus.time[-1]))
    d = float(versus[name].sel(time=t, method="nearest"))
    return float(ds[name].sel(time=t, method="nearest")) / d if d else math.nan


def _disc_n_ratio(ds, versus):
    return _final_ratio(ds, versus, "disc_n")


def _rates_ordered(ds, versus=None):
    """1 when the mean rates over the last third are ordered injected > accreted > lost, else 0."""
    r = mean_rates(ds)
    values = (r["injected_per_t"], r["accreted_per_t"], r["lost_per_t"])
    if not all(np.isfinite(values)):
        return math.nan
    return float(values[0] > values[1] > values[2])


def _radius_ratio(ds, versus):
    """disc_radius over the partner's (claim C4's measure)."""
    return _final_ratio(ds, versus, "disc_radius")


def _torus_peak_range(ds, versus=None):
    """The torus peak's range (max - min) over the last third of the run, over its median there:
    0 for a torus that keeps its radius (claim C4's second measure)."""
    t, peak = ds["time"].values, torus_peak(ds)
    if not t.size:
        return math.nan
    last = (t >= t[-1] * 2 / 3) & np.isfinite(peak)
    return float((peak[last].max() - peak[last].min()) / np.median(peak[last])) if last.any() else math.nan


#: Quantities of the run itself, from the record.json beside the reduced dataset (``table`` puts
#: them in the dataset's attributes): the absolute energy budget over the injected energy.
RECORD_METRICS = {"energy_error": ("health", "energy_error")}


def _with_record(ds: xr.Dataset, record_path: Path) -> xr.Dataset:
    """``ds`` with the RECORD_METRICS of ``record_path`` as attributes (NaN where it has none)."""
    record = json.loads(record_path.read_text()) if record_path.is_file() else {}
    for name, (section, key) in RECORD_METRICS.items():
        value = (record.get(section) or {}).get(key)
        ds.attrs[name] = math.nan if value is None else float(value)
    return ds


#: Quantities derived from one case (and the case named by ``versus``).
METRICS = {"disc_n_ratio": _disc_n_ratio, "rates_ordered": _rates_ordered, "radius_ratio": _radius_ratio,
           "torus_peak_range": _torus_peak_range}


def measure(target: dict, datasets: dict) -> float:
    """A target's value from the reduced datasets of one reading ({case: Dataset})."""
    ds = datasets.get(target["case"])
    versus = datasets.get(target.get("versus")) if "versus" in target else None
    if ds is None or ("versus" in target and versus is None):
        return math.nan
    if target["metric"] in METRICS:
        return METRICS[target["metric"]](ds, versus)
    if target["metric"] in RECORD_METRICS:
        return float(ds.attrs.get(target["metric"], math.nan))
    return _final(ds, target["metric"])


def distance(value: float, lo: float, hi: float) -> float:
    """How far a value lies outside [lo, hi], in units of the range's width (0 inside; a point range
    counts its value as the unit)."""
    if not np.isfinite(value):
        return math.inf
    width = hi - lo if hi > lo else max(abs(hi), 1.0)
    return max(lo - value, value - hi, 0.0) / width


def table(spec: dict, dataset_paths: dict) -> tuple[pd.DataFrame, pd.DataFrame]:
    """(rows, summary): one row per reading and target; one summary row per reading with its
    stream rate, the targets it meets and its summed distance from the others.

    ``dataset_paths``: {(reading, case): profiles.nc path}; a missing run gives NaN values.
    """
    rows, summary = [], []
    for reading in spec["readings"]:
        datasets = {}
        for case in cases_of(spec, reading):
            path = dataset_paths.get((reading, case))
            if path is not None and Path(path).is_file():
                with xr.open_dataset(path) as ds:
                    datasets[case] = _with_record(ds.load(), Path(path).parent / "record.json")
        met, far = 0, 0.0
        for t in spec["targets"]:
            value = measure(t, datasets)
            lo, hi = t["range"]
            d = distance(value, lo, hi)
            met += d == 0.0
            far += d
            rows.append({"reading": reading, "metric": t["metric"], "case": t["case"] + (
                f" / {t['versus']}" if "versus" in t else ""), "value": value, "paper": f"{lo:g} - {hi:g}",
                "meets": "yes" if d == 0.0 else ("no run" if not np.isfinite(value) else "no"),
                "distance": d, "source": t["source"]})
        first = datasets.get(spec["cases"][0])
        rate = mean_rates(first)["injected_per_t"] if first is not None else math.nan
        t_reached = {c: float(ds.attrs.get("t_reached", math.nan)) for c, ds in datasets.items()}
        stops = spec["readings"][reading].get("stop", {})
        summary.append({"reading": reading, "description": spec["readings"][reading]["description"],
                        "stream_per_t": rate, "targets_met": met, "targets": len(spec["targets"]),
                        "distance": far, "t_reached": ", ".join(f"{c}: {t:g}" for c, t in t_reached.items()),
                        "stopped": "\n".join(f"{c} at t = {s['t_end']:g}: {s['reason']}" for c, s in stops.items())})
    return pd.DataFrame(rows), pd.DataFrame(summary)


def run_table(spec: dict, dataset_paths: dict) -> pd.DataFrame:
    """One row per case, the readings side by side: each run's t reached, particle-steps and wall time
    (minutes, start-up and compilation included: runs of other code versions differ in it, not in
    particle-steps), energy budget (``RECORD_METRICS``) and disc N at its last snapshot, so that what a
    reading costs stands beside what it changes. A run not given is NaN."""
    cases = list(dict.fromkeys(c for r in spec["readings"] for c in cases_of(spec, r)))
    rows = []
    for case in cases:
        row = {"case": case}
        for reading in spec["readings"]:
            path = dataset_paths.get((reading, case))
            values = dict.fromkeys(("t", "particle-steps", "wall min", "energy error", "disc N"), math.nan)
            if case in cases_of(spec, reading) and path is not None and Path(path).is_file():
                with xr.open_dataset(path) as ds:
                    ds = _with_record(ds.load(), Path(path).parent / "record.json")
                values = {"t": float(ds.attrs.get("t_reached", math.nan)),
                          "particle-steps": float(ds.attrs.get("particle_steps", math.nan)),
                          "wall min": float(ds.attrs.get("wall_s", math.nan)) / 60.0,
                          "energy error": float(ds.attrs["energy_error"]), "disc N": _final(ds, "disc_n")}
            row.update({f"{reading}: {k}": v for k, v in values.items()})
        rows.append(row)
    return pd.DataFrame(rows)


def cases_of(spec: dict, reading: str) -> list[str]:
    """The cases a reading runs (its own list, else the file's)."""
    return spec["readings"][reading].get("cases", spec["cases"])


def closest(summary: pd.DataFrame, rows: pd.DataFrame | None = None) -> str:
    """The reading nearest the paper over the targets every reading measured (the summed distance
    of each from its range, in units of the range's width: a near miss counts for little, a
    factor of three for much); among equals the one meeting more targets. Without ``rows`` the
    summary's own distance (over all targets, a missing run infinitely far) is used."""
    if rows is not None:
        measured = rows.groupby(["metric", "case"])["distance"].transform(lambda d: np.isfinite(d).all())
        common = rows[measured.astype(bool)].groupby("reading")["distance"].sum()
        summary = summary.assign(common=summary["reading"].map(common).fillna(math.inf))
        ranked = summary.sort_values(["common", "targets_met"], ascending=[True, False])
    else:
        ranked = summary.sort_values(["distance", "targets_met"], ascending=[True, False])
    return str(ranked.iloc[0]["reading"])


def write(spec: dict, dataset_paths: dict, out_dir) -> tuple[pd.DataFrame, pd.DataFrame]:
    """calibration.{csv,md,html} (every row), calibration_summary.{csv,md,html} (one row per reading)
    and calibration_runs.{csv,md,html} (one row per case, ``run_table``)."""
    out_dir = Path(out_dir)
    rows, summary = table(spec, dataset_paths)
    best = closest(summary, rows)
    note = (f"Each reading runs {', '.join(spec['cases'])} at the `{spec['profile']}` profile; values at the "
            f"last snapshot (rates over the last third). Distance: how far outside the paper's range, in units "
            f"of its width. Closest reading (least summed distance over the targets every reading measured): "
            f"**{best}** ({summary.set_index('reading').loc[best, 'targets_met']} of {len(spec['targets'])} "
            f"targets met).")
    write_table(rows, out_dir / "calibration.csv", out_dir / "calibration.md",
                spec.get("title", "The L1 stream's calibration against the paper's numbers"), note)
    write_table(summary, out_dir / "calibration_summary.csv", out_dir / "calibration_summary.md",
                "Calibration readings", note)
    write_table(run_table(spec, dataset_paths), out_dir / "calibration_runs.csv", out_dir / "calibration_runs.md",
                "The runs of each reading", "Wall time in minutes (start-up and compilation included; runs recorded at "
                "other code versions differ in it, not in particle-steps); energy error: the run's absolute energy "
                "budget over the energy it was given (record.json).")
    return rows, summary
