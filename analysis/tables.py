"""Rate tables (SPEC §8; paper Figs. 34–36): mean rates over the last part of each run.

A run's mean rate of mass transfer (injected), accretion (through R_in) and outflow (beyond
R_out) is the change of the cumulative count over the window divided by its length; the
window is the last third of the time the run reached (``WINDOW_FRACTION``), where the
paper's rates have settled. Written in particles per unit time and in g/s (particle mass ×
M0 / t0), as CSV, Markdown and HTML (the HTML is what the Snakemake report shows;
``write_table`` writes the three for every table of the project).
"""
from __future__ import annotations

import html
import re
from pathlib import Path

import numpy as np
import pandas as pd
import xarray as xr

WINDOW_FRACTION = 1.0 / 3.0
RATES = ("injected", "accreted", "lost")


def mean_rates(ds: xr.Dataset, fraction: float = WINDOW_FRACTION) -> dict:
    """Mean rates of one profile dataset over the last ``fraction`` of its rate series."""
    row = {"case_id": ds.attrs["case_id"], "status": ds.attrs["status"],
           "t_reached": float(ds.attrs["t_reached"]), "n_domain_end": np.nan}
    for col in RATES:
        row[f"{col}_per_t"] = np.nan
        row[f"{col}_g_s"] = np.nan
    if "rate_time" not in ds.coords or ds.sizes["rate_time"] < 2:
        row["window"] = ""
        return row
    t = ds["rate_time"].values
    t0 = t[-1] - fraction * (t[-1] - t[0])
    k0 = int(np.searchsorted(t, t0 - 1e-12))
    span = t[-1] - t[k0]
    row["window"] = f"[{t[k0]:.4g}, {t[-1]:.4g}]"
    row["n_domain_end"] = float(ds["n_domain"].values[-1])
    g_per = float(ds.attrs.get("g_per_s_per_rate", np.nan))
    for col in RATES:
        counts = ds[col].values
        rate = (counts[-1] - counts[k0]) / span if span > 0 else np.nan
        row[f"{col}_per_t"] = rate
        row[f"{col}_g_s"] = rate * g_per
    return row


def rates_table(dataset_paths) -> pd.DataFrame:
    rows = []
    from lmcb.analysis.reduce import open_profiles

    for path in dataset_paths:
        with open_profiles(path) as ds:
            rows.append(mean_rates(ds))
    return pd.DataFrame(rows)


def _inline_markdown(text: str) -> str:
    """The Markdown of a table's note (``**bold**``, ```code```) as HTML, everything else escaped."""
    text = html.escape(text)
    text = re.sub(r"\*\*(.+?)\*\*", r"<b>\1</b>", text)
    text = re.sub(r"\*(.+?)\*", r"<i>\1</i>", text)
    return re.sub(r"`(.+?)`", r"<code>\1</code>", text)


def breakable_headers(df: pd.DataFrame) -> pd.DataFrame:
    """``df`` with a break opportunity (a zero-width space) after each underscore of its column names,
    so that an HTML table of many columns wraps its headers instead of running off the page."""
    return df.rename(columns=lambda c: str(c).replace("_", "_\u200b"))


def html_table(df: pd.DataFrame, title: str, note: str = "", floatfmt: str = ".4g") -> str:
    """A table as a standalone HTML page: its title, note and the table, wrapping within the page."""
    body = breakable_headers(df).to_html(index=False, na_rep="–", float_format=lambda x: format(x, floatfmt),
                                         border=0, classes="lmcb-table")
    style = ("body{font-family:sans-serif;margin:1em;max-width:100%} p{max-width:60em}"
             "table.lmcb-table{border-collapse:collapse;font-size:0.85em;width:100%;table-layout:auto}"
             "table.lmcb-table th,table.lmcb-table td{border:1px solid #ccc;padding:2px 5px;text-align:left;"
             "overflow-wrap:break-word;vertical-align:top}"
             "table.lmcb-table th{background:#eee;font-size:0.9em}")
    return (f"<!DOCTYPE html>\n<html><head><meta charset='utf-8'><title>{html.escape(title)}</title>"
            f"<style>{style}</style></head>\n<body><h1>{html.escape(title)}</h1>\n<p>{_inline_markdown(note)}</p>\n"
            f"{body}\n</body></html>\n")


def write_table(df: pd.DataFrame, csv_path, md_path, title: str, note: str = "", html: bool = True,
                floatfmt: str = ".4g") -> None:
    """CSV and Markdown side by side, and the HTML page of the table beside the Markdown (``html``:
    what the Snakemake report shows), each written atomically."""
    files = [(Path(csv_path), df.to_csv(index=False)),
             (Path(md_path), f"# {title}\n\n{note}\n\n" + df.to_markdown(index=False, floatfmt=floatfmt) + "\n")]
    if html:
        files.append((Path(md_path).with_suffix(".html"), html_table(df, title, note, floatfmt)))
    for path, text in files:
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        tmp.write_text(text)
        tmp.replace(path)


def write_rates_table(dataset_paths, out_dir) -> pd.DataFrame:
    df = rates_table(dataset_paths)
    note = (f"Mean rates over the last {WINDOW_FRACTION:.3g} of each run's time (window column), "
            "in particles per unit time (t0) and in g/s (particle mass × M0 / t0). Runs that did not "
            "complete show their status; their window ends where they stopped.")
    write_table(df, Path(out_dir) / "rates.csv", Path(out_dir) / "rates.md", "Rate table (paper Figs. 34-36)", note)
    return df
