"""The paper's figure families (SPEC §8), drawn from the per-case profile datasets.

``experiments/figures.yaml`` says which family draws each of Figs. 1–39 and from which cases;
``draw_figure(fig_id, datasets, out, specs)`` draws one. Conventions of the paper:

- xy and (r_xy, z) maps: a linear 16-colour scale, colour 1 dark grey (≤ min), colour 16 cyan
  (≥ max), 14 equal bins between; [min, max] and N printed on each panel. One range per figure
  (the 1st–99th percentile over its panels) so that panels compare.
- radial profiles of v carry the Keplerian curve sqrt(M1 / r_xy); of ε, S r_xy^−3/2 for
  S = 0.1, 0.2, 0.3.
- A case that is missing or whose run failed is drawn as a labelled empty panel: the figure
  still says what it should show, never silently less.
"""
from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import BoundaryNorm, ListedColormap  # noqa: E402

from lmcb.analysis.reduce import emission_line  # noqa: E402
from lmcb.engine.yamlio import load_yaml  # noqa: E402

FAMILIES = ("xy_map", "rz_map", "profiles", "histograms", "rates", "emission_line")
LABEL = {"rho": r"$\rho$", "v": "$v$", "eps": r"$\varepsilon$", "h": "$h$", "nn": "$N_n$"}
S_CURVES = (0.1, 0.2, 0.3)
M1 = 0.5  # primary mass in units of M0 (SPEC §1); the datasets carry velocities about it


class FigureError(ValueError):
    """An unknown figure id or a malformed figures file."""


def load_figure_specs(path) -> dict:
    """The figure definitions of ``path`` (``experiments/figures.yaml``), checked."""
    specs = load_yaml(Path(path).read_text())
    for fig_id, spec in specs.items():
        if spec.get("family") not in FAMILIES:
            raise FigureError(f"{fig_id}: family {spec.get('family')!r}; allowed: {', '.join(FAMILIES)}")
        if not spec.get("cases"):
            raise FigureError(f"{fig_id}: no cases")
    return specs


def sixteen_colours():
    """The paper's scale: 14 colours inside [min, max], dark grey below, cyan above."""
    return ListedColormap(plt.get_cmap("turbo")(np.linspace(0.05, 0.95, 14))).with_extremes(under="dimgrey",
                                                                                              over="cyan")


def _quantity(ds, q):
    if q == "v":
        return np.sqrt(ds["particle_vx"] ** 2 + ds["particle_vy"] ** 2 + ds["particle_vz"] ** 2).values
    return ds[f"particle_{q}"].values


def _panel_title(case_id, ds):
    if ds is None:
        return f"{case_id}\n(missing: not in this profile's selection, or not run)"
    status = ds.attrs.get("status", "")
    title = f"{case_id}  t = {ds.attrs.get('scatter_time', float('nan')):.3g}"
    if status != "completed":
        title += f"\n[{status} at t = {ds.attrs.get('t_reached', float('nan')):.3g}]"
    return title


def _empty(ax, text="no data"):
    """A panel with nothing to draw: its message alone, no axes pretending to a 0-1 range."""
    ax.set_axis_off()
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, fontsize=8, color="0.4")


def _grid(n, ncols=None, panel=(4.2, 3.6)):
    ncols = ncols or (2 if n > 1 else 1)
    nrows = math.ceil(n / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(panel[0] * ncols, panel[1] * nrows), squeeze=False,
                             layout="constrained")
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n])


def _shared_range(datasets, cases, q):
    values = [_quantity(datasets[c], q) for c in cases if datasets.get(c) is not None
              and datasets[c].sizes.get("particle", 0)]
    values = np.concatenate(values) if values else np.array([])
    values = values[np.isfinite(values)]
    if not values.size:
        return 0.0, 1.0
    lo, hi = np.percentile(values, [1, 99])
    return (float(lo), float(hi)) if hi > lo else (float(lo), float(lo) + 1.0)


def _map(fig_id, spec, datasets, out, plane):
    q = spec.get("quantity", "rho")
    cases = spec["cases"]
    lo, hi = _shared_range(datasets, cases, q)
    cmap = sixteen_colours()
    norm = BoundaryNorm(np.linspace(lo, hi, 15), cmap.N)  # out of range -> under/over colours
    fig, axes = _grid(len(cases), ncols=1 if plane == "rz" else 2,
                      panel=(4.2, 4.0) if plane == "xy" else (6.0, 2.4))
    for ax, case in zip(axes, cases):
        ds = datasets.get(case)
        ax.set_title(_panel_title(case, ds), fontsize=7)
        if ds is None or not ds.sizes.get("particle", 0):
            if plane == "xy":
                ax.set_aspect("equal")  # the box its neighbours have, so its title sits level with theirs
            _empty(ax, "not run" if ds is None else "no particles")
            continue
        x, y, z = ds["particle_x"].values, ds["particle_y"].values, ds["particle_z"].values
        c = _quantity(ds, q)
        order = np.argsort(c)  # dense gas drawn on top
        size = float(np.clip(4e3 / max(len(x), 1), 0.2, 4.0))  # dots that neither vanish nor blot
        if plane == "xy":
            ax.scatter(x[order], y[order], c=c[order], s=size, cmap=cmap, norm=norm, linewidths=0)
            ax.set_xlim(-0.6, 0.7)
            ax.set_ylim(-0.6, 0.6)
            ax.set_aspect("equal")
            ax.set_xlabel("x")
            ax.set_ylabel("y")
        else:
            ax.scatter(np.hypot(x, y)[order], z[order], c=c[order], s=size, cmap=cmap, norm=norm, linewidths=0)
            ax.set_xlim(0.0, 0.6)
            ax.set_ylim(-0.15, 0.15)
            ax.set_xlabel("$r_{xy}$")
            ax.set_ylabel("z")
        ax.text(0.02, 0.02, f"{LABEL[q]} in [{lo:.3g}, {hi:.3g}]   N = {len(x)}", transform=ax.transAxes, fontsize=7)
    sm = plt.cm.ScalarMappable(norm=norm, cmap=cmap)
    fig.colorbar(sm, ax=axes, shrink=0.8, extend="both", label=LABEL[q])
    _save(fig, fig_id, spec, out)


def _profiles(fig_id, spec, datasets, out):
    q = spec.get("quantity", "rho")
    cases = spec["cases"]
    fig, axes = plt.subplots(len(cases), 2, figsize=(9, 2.6 * len(cases)), squeeze=False, layout="constrained")
    for row, case in zip(axes, cases):
        ds = datasets.get(case)
        row[0].set_title(_panel_title(case, ds), fontsize=7)
        for ax, kind, xname in ((row[0], "radial", "r_bin"), (row[1], "vertical", "z_bin")):
            ax.set_xlabel("$r_{xy}$" if kind == "radial" else "z")
            ax.set_ylabel(LABEL[q])
            if ds is None or not ds.sizes.get("particle", 0):
                _empty(ax, "not run" if ds is None else "no particles")
                continue
            in_disc = ds["particle_in_disc"].values.astype(bool)
            xs = (np.hypot(ds["particle_x"].values, ds["particle_y"].values) if kind == "radial"
                  else ds["particle_z"].values)[in_disc]
            ax.scatter(xs, _quantity(ds, q)[in_disc], s=0.4, color="0.5", linewidths=0)
            last = ds.isel(time=-1)
            centres = ds[xname].values
            ax.plot(centres, last[f"{kind}_{q}_p50"].values, color="k", lw=1, label="median")
            ax.fill_between(centres, last[f"{kind}_{q}_p10"].values, last[f"{kind}_{q}_p90"].values,
                            color="k", alpha=0.15, lw=0, label="10-90 %")
            if kind == "radial":
                r = np.linspace(0.01, 0.6, 200)
                if q == "v":
                    ax.plot(r, np.sqrt(M1 / r), color="r", lw=1, label="Keplerian")
                    ax.set_ylim(0, max(1.0, np.nanmax(last[f"{kind}_v_p90"].values, initial=1.0) * 1.2))
                if q == "eps":
                    for s in S_CURVES:
                        ax.plot(r, s * r ** -1.5, color="r", lw=0.8, ls="--")
                    ax.set_yscale("log")
                ax.set_xlim(0, 0.6)
            else:
                ax.set_xlim(-0.15, 0.15)
            ax.text(0.98, 0.92, f"N = {int(in_disc.sum())}", ha="right", transform=ax.transAxes, fontsize=7)
    axes[0][0].legend(fontsize=6, loc="lower left")  # the upper right holds the panel's N
    _save(fig, fig_id, spec, out)


def _histograms(fig_id, spec, datasets, out):
    quantities = spec.get("quantity", ["h", "nn"])
    fig, axes = plt.subplots(len(quantities), 1, figsize=(6, 3 * len(quantities)), squeeze=False, layout="constrained")
    for ax, q in zip(axes[:, 0], quantities):
        for case in spec["cases"]:
            ds = datasets.get(case)
            if ds is None:
                ax.plot([], [], label=f"{case} (missing)")
                continue
            counts = ds[f"{q}_hist"].isel(time=-1).values
            ax.step(ds[f"{q}_bin"].values, counts, where="mid", label=f"{case}: N = {int(counts.sum())}")
        ax.set_xscale("log")
        ax.set_xlabel(LABEL[q])
        ax.set_ylabel("particles per bin")
        ax.legend(fontsize=6)
    _save(fig, fig_id, spec, out)


def _rates(fig_id, spec, datasets, out):
    fig, axes = _grid(len(spec["cases"]), ncols=1, panel=(7.0, 2.2))
    for ax, case in zip(axes, spec["cases"]):
        ds = datasets.get(case)
        ax.set_title(_panel_title(case, ds), fontsize=7)
        if ds is None or "rate_time" not in ds.coords:
            _empty(ax, "not run" if ds is None else "no rates")
            continue
        t = ds["rate_time"].values
        for col, colour in (("injected_rate", "C0"), ("accreted_rate", "C1"), ("lost_rate", "C2")):
            ax.plot(t, ds[col].values, color=colour, lw=0.8, label=col.split("_")[0])
        first = np.flatnonzero(np.isfinite(ds["injected_rate"].values))[:1]
        if first.size and t[first[0]] <= 2 * np.diff(t).max(initial=0.0):
            # Every L1 site is empty at t = 0 and fills at once: the first interval's injected rate
            # holds one particle per site on top of the stream's (the rate tables' window omits it).
            ax.plot(t[first], ds["injected_rate"].values[first], "o", mfc="none", color="C0", ms=5,
                    label="first interval: the empty L1 sites fill")
        ax.set_ylabel("particles / time")
        if "g_per_s_per_rate" in ds.attrs:
            sec = ax.secondary_yaxis("right", functions=(lambda y, f=ds.attrs["g_per_s_per_rate"]: y * f,
                                                         lambda y, f=ds.attrs["g_per_s_per_rate"]: y / f))
            sec.set_ylabel("g/s", fontsize=7)
    axes[-1].set_xlabel("t")
    axes[0].legend(fontsize=6, ncol=4)
    _save(fig, fig_id, spec, out)


def _emission(fig_id, spec, datasets, out):
    fig, axes = _grid(len(spec["cases"]), ncols=1, panel=(6.0, 2.4))
    for ax, case in zip(axes, spec["cases"]):
        ds = datasets.get(case)
        ax.set_title(_panel_title(case, ds), fontsize=7)
        if ds is None:
            _empty(ax, "not run")
            continue
        for view in ds["view_name"].values:
            ax.plot(ds["v_los"].values, emission_line(ds, str(view)).values, lw=0.8, label=str(view))
        ax.set_ylabel("flux / peak(-z)")
    axes[-1].set_xlabel(r"$\Delta\lambda/\lambda$ [v$_0$]")
    axes[0].legend(fontsize=6, ncol=4)
    _save(fig, fig_id, spec, out)


def _save(fig, fig_id, spec, out):
    fig.suptitle(f"{fig_id}: {spec.get('caption', '')}", fontsize=8, wrap=True)
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp" + out.suffix)
    fig.savefig(tmp, dpi=110)  # constrained layout already fits the labels: "tight" would draw it twice
    plt.close(fig)
    tmp.replace(out)


DRAW = {"xy_map": lambda *a: _map(*a, plane="xy"), "rz_map": lambda *a: _map(*a, plane="rz"),
        "profiles": _profiles, "histograms": _histograms, "rates": _rates, "emission_line": _emission}


def draw_figure(fig_id: str, datasets: dict, out, specs: dict) -> None:
    """Draw figure ``fig_id`` of ``specs`` (:func:`load_figure_specs`) from
    ``{case_id: xarray.Dataset or None}`` into ``out`` (PNG)."""
    if fig_id not in specs:
        raise FigureError(f"figure {fig_id!r} does not exist; allowed: {', '.join(specs)}")
    spec = specs[fig_id]
    DRAW[spec["family"]](fig_id, spec, datasets, out)
