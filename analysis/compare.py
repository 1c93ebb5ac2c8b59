"""Comparison reports across experiments (``lmcb compare A B [C ...]``).

An item is a case id (its run at a profile), a run id of the results database (any code
version, also one whose files were since overwritten: the database keeps its metrics), or the
name of a standard report of ``experiments/reports.yaml`` (which expands to its cases). The
first item is the reference. The report sets side by side: the parameters that differ; status,
health and cost; the disc diagnostics and mean rates at the end of each run; the differences
from the reference that exceed the tolerances of ``TOLERANCES`` (each with its reason); and
overlays of the diagnostics against time, the radial profiles, the rates and the −z emission
line. Written as HTML (figures embedded) and a Markdown summary beside it.
"""
from __future__ import annotations

import base64
import html
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pandas as pd  # noqa: E402
import xarray as xr  # noqa: E402

from lmcb.analysis.reduce import emission_line  # noqa: E402
from lmcb.analysis.tables import breakable_headers, mean_rates  # noqa: E402

# metric: (relative tolerance, reason). The run-to-run differences the study cares about.
TOLERANCES = {
    "disc_n": (0.20, "claim C12's 'changes little' threshold"),
    "disc_radius": (0.20, "claim C12's threshold"),
    "disc_thickness": (0.20, "claims C2/C13 compare thickness ratios well beyond 20 %"),
    "torus_peak": (0.20, "claim C4: a torus that keeps its radius"),
    "accreted_per_t": (0.20, "claim C10 compares accretion rates between gamma values"),
    "us_per_particle_step": (0.25, "timings on the shared 2-core machine scatter by up to ~25 %"),
}
ENERGY_ERROR_LIMIT = 0.05  # an energy budget open by more than 5 % makes a run's numbers suspect


class CompareError(ValueError):
    """An item that names no run, dataset or report."""


@dataclass
class Item:
    label: str
    case_id: str
    record: dict
    dataset: xr.Dataset | None = None
    metrics: pd.DataFrame | None = None   # long form: time, name, value (from the database)
    run_id: str | None = None
    notes: list = field(default_factory=list)


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _open_db(db_url):
    if not db_url:
        return None
    try:
        from lmcb.analysis.db import connect
    except ImportError:
        return None
    try:
        return connect(db_url)
    except Exception:  # a comparison of files must not fail because no database exists yet
        return None


def resolve_items(names, profile: str, results="results", db_url=None, reports=None) -> list[Item]:
    """Turn command-line names into items (report names expand to their cases)."""
    expanded = []
    for name in names:
        if reports and name in reports:
            expanded += list(reports[name]["cases"])
        else:
            expanded.append(name)
    db = _open_db(db_url)
    items = []
    for name in expanded:
        items.append(_resolve_one(name, profile, Path(results), db))
    if len(items) < 2:
        raise CompareError("compare needs at least two items (case ids, run ids or a report name)")
    return items


def _resolve_one(name, profile, results: Path, db) -> Item:
    run_dir = results / profile / name
    if (run_dir / "record.json").is_file():
        record = json.loads((run_dir / "record.json").read_text())
        item = Item(label=name, case_id=name, record=record)
        nc = run_dir / "profiles.nc"
        if nc.is_file():
            item.dataset = xr.open_dataset(nc)
        else:
            item.notes.append("no profile dataset (not reduced)")
        if db is not None:
            try:
                run = db.latest_run(name, profile)
            except Exception:
                run = None
            if run:
                item.run_id = run["run_id"]
        return item
    if db is not None:
        try:
            run = db.run(name)
        except Exception:
            run = None
        if run:
            record = _record_from_db_row(run)
            item = Item(label=f"{run['case_id']} [{run['run_id'][:8]}, {run['code_version']}]",
                        case_id=run["case_id"], record=record, run_id=run["run_id"])
            item.metrics = db.metrics(run_ids=[run["run_id"]])
            item.notes.append("from the results database (metrics only: the run's files may have been replaced)")
            return item
    raise CompareError(f"{name!r}: no run directory {run_dir} and no run id of that name in the database; "
                       "give a case id that has run at this profile, a run id, or a report name")


def _record_from_db_row(run: dict) -> dict:
    config = run.get("config")
    if isinstance(config, str):
        config = json.loads(config)
    health = run.get("health")
    if isinstance(health, str):
        health = json.loads(health)
    keys = ("case_id", "status", "error", "t_end", "t_reached", "steps", "particle_steps", "wall_s", "cpu_s",
            "compile_s", "code_version")
    rec = {k: run.get(k) for k in keys}
    rec.update(config=config or {}, health=health or {})
    return rec


# -- tables -------------------------------------------------------------------------------------
def parameter_table(items) -> pd.DataFrame:
    flat = [_flatten(it.record.get("config", {})) for it in items]
    keys = sorted(set().union(*flat))
    rows = [{"key": k, **{it.label: f.get(k, "—") for it, f in zip(items, flat)}}
            for k in keys if len({json.dumps(f.get(k), sort_keys=True, default=str) for f in flat}) > 1
            and k not in ("name", "description")]
    return pd.DataFrame(rows)


def _final(item: Item, name: str):
    if item.dataset is not None and name in item.dataset:
        values = item.dataset[name].values
        return float(values[-1]) if values.size else math.nan
    if item.metrics is not None and len(item.metrics):
        m = item.metrics[item.metrics["name"] == name]
        if len(m):
            return float(m.sort_values("time")["value"].iloc[-1])
    return math.nan


def summary_table(items) -> pd.DataFrame:
    from lmcb.analysis.db import loop_cost

    rows = []
    for it in items:
        r = it.record
        h = r.get("health") or {}
        loop_s, timed = loop_cost(r)  # compilation out, as in the claims and the accuracy-cost table
        row = {"item": it.label, "status": r.get("status"), "t_reached": r.get("t_reached"),
               "steps": r.get("steps"), "particle_steps": r.get("particle_steps") or 0, "wall_s": r.get("wall_s"),
               "compile_s": r.get("compile_s"),
               "us_per_particle_step": 1e6 * loop_s / timed if timed else math.nan,
               "energy_error": h.get("energy_error"), "min_density": h.get("min_density"),
               "nonfinite_events": h.get("nonfinite_events")}
        for name in ("disc_n", "disc_radius", "disc_thickness", "torus_peak", "kepler_deviation", "s_fit",
                     "nn_median"):
            row[name] = _final(it, name)
        if it.dataset is not None:
            rates = mean_rates(it.dataset)
            row.update({k: rates[k] for k in ("injected_per_t", "accreted_per_t", "lost_per_t", "accreted_g_s")})
        rows.append(row)
    return pd.DataFrame(rows)


def differences(summary: pd.DataFrame) -> pd.DataFrame:
    """Rows where an item differs from the reference (first) by more than the metric's tolerance."""
    ref = summary.iloc[0]
    rows = []
    for _, row in summary.iloc[1:].iterrows():
        for metric, (tol, reason) in TOLERANCES.items():
            a, b = ref.get(metric), row.get(metric)
            if a is None or b is None or not (np.isfinite(a) and np.isfinite(b)):
                continue
            rel = (b - a) / abs(a) if a else (math.inf if b else 0.0)
            if abs(rel) > tol:
                rows.append({"item": row["item"], "metric": metric, "reference": a, "value": b,
                             "relative": rel, "tolerance": tol, "reason": reason})
        e = row.get("energy_error")
        if e is not None and np.isfinite(e) and e > ENERGY_ERROR_LIMIT:
            rows.append({"item": row["item"], "metric": "energy_error", "reference": ref.get("energy_error"),
                         "value": e, "relative": math.nan, "tolerance": ENERGY_ERROR_LIMIT,
                         "reason": "energy budget open by more than 5 %"})
        if row.get("status") != "completed":
            rows.append({"item": row["item"], "metric": "status", "reference": ref.get("status"),
                         "value": row.get("status"), "relative": math.nan, "tolerance": math.nan,
                         "reason": "the run did not complete"})
    return pd.DataFrame(rows, columns=["item", "metric", "reference", "value", "relative", "tolerance", "reason"])


# -- figures ------------------------------------------------------------------------------------
def _series(item: Item, name: str):
    if item.dataset is not None and name in item.dataset:
        return item.dataset["time"].values, item.dataset[name].values
    if item.metrics is not None and len(item.metrics):
        m = item.metrics[item.metrics["name"] == name].sort_values("time")
        return m["time"].to_numpy(), m["value"].to_numpy()
    return np.array([]), np.array([])


def _png(fig) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100, bbox_inches="tight")
    plt.close(fig)
    return base64.b64encode(buf.getvalue()).decode()


def _code_unit(items, var: str, symbol: str) -> str:
    """``[symbol = value]`` of a code unit, read from the first dataset that has ``var`` (its ``units``,
    or ``t0_s`` for time); ``[symbol]`` alone when no dataset says; empty for a pure number."""
    for it in items:
        ds = it.dataset
        if ds is None or var not in ds.variables:
            continue
        attrs = ds[var].attrs
        if "t0_s" in attrs:
            return f" [{symbol} = {attrs['t0_s']:.4g} s]"
        unit = attrs.get("units", "")
        return "" if unit in ("", "1") else f" [{symbol} = {unit}]"
    return f" [{symbol}]" if symbol else ""


def overlay_figures(items) -> dict:
    figs = {}
    t_label = "t" + _code_unit(items, "time", "$t_0$")
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.4), layout="constrained")
    ylabels = {"disc_n": "disc particles", "disc_radius": "disc radius" + _code_unit(items, "disc_radius", "$r_0$"),
               "disc_thickness": "angular thickness |z|/$r_{xy}$ (90th percentile)"}
    for ax, name in zip(axes, ("disc_n", "disc_radius", "disc_thickness")):
        for it in items:
            t, v = _series(it, name)
            ax.plot(t, v, lw=1, label=it.label)
        ax.set_xlabel(t_label)
        ax.set_ylabel(ylabels[name])
        ax.set_title(name)
    axes[0].legend(fontsize=6)
    figs["Disc diagnostics against time"] = _png(fig)

    with_ds = [it for it in items if it.dataset is not None]
    if with_ds:
        fig, axes = plt.subplots(1, 3, figsize=(13, 3.4), layout="constrained")
        for ax, q in zip(axes, ("rho", "eps", "v")):
            for it in with_ds:
                ds = it.dataset
                ax.plot(ds["r_bin"].values, ds[f"radial_{q}_p50"].isel(time=-1).values, lw=1, label=it.label)
            ax.set_xlabel("$r_{xy}$" + _code_unit(with_ds, "r_bin", "$r_0$"))
            symbol = {"rho": r"$\rho_0$", "eps": r"$\varepsilon_0$", "v": "$v_0$"}[q]
            ax.set_ylabel({"rho": r"$\rho$", "eps": r"$\varepsilon$", "v": "v"}[q]
                          + _code_unit(with_ds, f"radial_{q}_p50", symbol))
            ax.set_title(f"median {q} of disc particles at the last snapshot")
            if q != "v":
                ax.set_yscale("log")
        r = np.linspace(0.01, 0.6, 100)
        axes[2].plot(r, np.sqrt(0.5 / r), "r--", lw=0.8, label="Keplerian")
        axes[2].legend(fontsize=6)
        figs["Radial profiles"] = _png(fig)

        fig, axes = plt.subplots(1, 2, figsize=(11, 3.4), layout="constrained")
        for it in with_ds:
            ds = it.dataset
            if "rate_time" in ds.coords:
                axes[0].plot(ds["rate_time"].values, ds["accreted"].values, lw=1, label=f"{it.label} accreted")
                axes[0].plot(ds["rate_time"].values, ds["injected"].values, lw=0.6, ls=":")
            axes[1].plot(ds["v_los"].values, emission_line(ds, "x+y").values, lw=1, label=it.label)
        axes[0].set_xlabel("t" + _code_unit(with_ds, "rate_time", "$t_0$"))
        axes[0].set_ylabel("particles (cumulative)")
        axes[0].set_title("cumulative accreted (solid) and injected (dotted)")
        axes[1].set_xlabel("$v_{los}$" + _code_unit(with_ds, "v_los", "$v_0$"))
        axes[1].set_ylabel("line flux / peak of the -z view")
        axes[1].set_title("edge-on (x+y) emission line, normalised to the -z peak")
        axes[1].legend(fontsize=6)
        figs["Rates and emission lines"] = _png(fig)

        budget = [it for it in with_ds if "energy_time" in it.dataset.coords]
        if budget:
            fig, ax = plt.subplots(figsize=(7, 3.4), layout="constrained")
            for it in budget:
                ax.plot(it.dataset["energy_time"].values, it.dataset["budget_error"].values, lw=1, label=it.label)
            ax.axhline(0.0, color="0.6", lw=0.6)
            ax.set_xlabel("t" + _code_unit(budget, "energy_time", "$t_0$"))
            ax.set_ylabel(r"$(E_{domain} + E_{out} - E_{in})\,/\,|E_{in}|$")
            # runs made before energy.csv (or resumed from a checkpoint older than it) have no series
            missing = [it.label for it in with_ds if it not in budget]
            ax.set_title("signed energy budget error (energy.csv)"
                         + (f"; not recorded for {', '.join(missing)}" if missing else ""), fontsize=8)
            ax.legend(fontsize=6)
            figs["Energy budget against time"] = _png(fig)
    return figs


# -- output -------------------------------------------------------------------------------------
def _md(df: pd.DataFrame) -> str:
    return df.to_markdown(index=False, floatfmt=".4g") if len(df) else "_none_"


def _by_item(summary: pd.DataFrame) -> pd.DataFrame:
    """The summary with one column per item and one row per quantity: two to five items fit a page
    side by side, where some twenty quantities as columns ran off it."""
    def fmt(v):
        return "—" if v is None or (isinstance(v, float) and math.isnan(v)) else (
            format(v, ".4g") if isinstance(v, float) else v)

    table = summary.set_index("item").T.map(fmt)
    table.columns.name = None
    return table.rename_axis("quantity").reset_index()


def build_report(items, title: str, description: str = "") -> tuple[str, str]:
    """(html, markdown) of a comparison."""
    params, summary = parameter_table(items), summary_table(items)
    diffs = differences(summary)
    tol = pd.DataFrame([{"metric": k, "relative tolerance": v[0], "reason": v[1]} for k, v in TOLERANCES.items()])
    notes = [f"- {it.label}: {n}" for it in items for n in it.notes]
    md = "\n\n".join([
        f"# {title}", description, f"Reference: **{items[0].label}**.",
        "## Parameters that differ", _md(params),
        "## Status, health, cost and disc at the end", _md(summary),
        "## Differences beyond tolerance", _md(diffs),
        "## Tolerances", _md(tol),
    ] + (["## Notes", "\n".join(notes)] if notes else [])) + "\n"
    figs = overlay_figures(items)
    table = lambda df: breakable_headers(df).to_html(index=False, float_format=lambda x: f"{x:.4g}", na_rep="—",  # noqa: E731
                                                     border=0)
    body = [f"<h1>{html.escape(title)}</h1>", f"<p>{html.escape(description)}</p>",
            f"<p>Reference: <b>{html.escape(items[0].label)}</b></p>",
            "<h2>Parameters that differ</h2>", table(params) if len(params) else "<p>none</p>",
            "<h2>Status, health, cost and disc at the end</h2>", table(_by_item(summary)),
            "<h2>Differences beyond tolerance</h2>", table(diffs) if len(diffs) else "<p>none</p>",
            "<h2>Tolerances</h2>", table(tol)]
    for caption, data in figs.items():
        body += [f"<h2>{html.escape(caption)}</h2>", f'<img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">']
    if notes:
        body += ["<h2>Notes</h2><ul>"] + [f"<li>{html.escape(n[2:])}</li>" for n in notes] + ["</ul>"]
    # Tables fit the page: headers break after their underscores, case ids at their hyphens, long
    # text (errors) at its spaces, instead of the table running off the page.
    style = ("body{font-family:sans-serif;max-width:1400px;margin:auto;padding:0 1em}"
             "table{border-collapse:collapse;font-size:12px;width:100%;table-layout:auto}"
             "td,th{padding:2px 5px;border-bottom:1px solid #ddd;vertical-align:top;overflow-wrap:break-word}"
             "th{font-size:11px} img{max-width:100%}")
    page = (f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{style}</style></head><body>{''.join(body)}</body></html>\n")
    return page, md


def write_report(items, out_html, title: str, description: str = "") -> Path:
    page, md = build_report(items, title, description)
    out_html = Path(out_html)
    out_html.parent.mkdir(parents=True, exist_ok=True)
    for path, text in ((out_html, page), (out_html.with_suffix(".md"), md)):
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(text)
        tmp.replace(path)
    return out_html
