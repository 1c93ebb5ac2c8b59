"""Rate tables (SPEC §8; paper Figs. 34–36): mean rates over the last part of each run.

A run's mean rate of mass transfer (injected), accretion (through R_in) and outflow (beyond
R_out) is the change of the cumulative count over the window divided by its length; the
window is the last third of the time the run reached (``WINDOW_FRACTION``), where the
paper's rates have settled. Written in particles per unit time and in g/s (particle mass ×
M0 / t0), as CSV and Markdown.
"""
from __future__ import annotations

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


def write_table(df: pd.DataFrame, csv_path, md_path, title: str, note: str = "") -> None:
    """CSV and Markdown side by side, each written atomically."""
    for path, text in ((Path(csv_path), df.to_csv(index=False)),
                       (Path(md_path), f"# {title}\n\n{note}\n\n" + df.to_markdown(index=False, floatfmt=".4g") + "\n")):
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
